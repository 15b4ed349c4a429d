"""Rendering an env's vehicle: `rgb_array` frames (Pillow, no display) and a live rerun view.

`EpisodeView(core, i, mode, size)` follows vehicle i of a `QuadCore` through its episodes
(`restart` at a reset, `advance` after each step) and draws it on `render()`:

- "rgb_array": an (H, W, 3) uint8 frame. A fixed perspective camera frames the task (the
  whole reference path and the start), world z up: a ground grid (1 m), the reference path,
  waypoints and landing pad, the path flown so far (trail), the vehicle's shadow, the vehicle
  itself (arms, rotor discs coloured by speed from blue at rest to red at omega_max, a yellow
  nose), a close-up inset that follows it, and an overlay (task, time, position error, phase,
  rotor speed bars). Drawn with Pillow on a 2x canvas and averaged down (antialiasing); the
  static scene is drawn once per env. Why Pillow: it ships with matplotlib (no new
  dependency), draws without a display, and a frame costs a few milliseconds
  (`benchmarks/speed/bench_envs.py`); matplotlib's own 3D axes took tens of milliseconds.
- "human": the same episode streamed live to a spawned rerun viewer (`quad_env.envs.recording`'s
  entities). Where no viewer can start (no display), a warning says so once and the
  episode runs on without rendering.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np

from ..dynamics.layout import POS, QUAT, ROTOR
from ..rotations import quat_to_rotmat

SUPERSAMPLE = 2
TRAIL_MAX = 3000  # points of the flown path kept (60 s at 50 Hz)
PROP_RADIUS = 0.1397  # 11-inch propeller [m] (the report's 11x3.7)
BACKGROUND = (236, 240, 245)
GROUND = (214, 222, 214)
GRID = (185, 196, 185)
REFERENCE = (120, 200, 130)
TRAIL = (240, 120, 20)
SHADOW = (150, 160, 150)
TEXT = (30, 30, 40)


# rotor colours: blue at rest, green at hover speed, red at omega_max (linear between)
_STOPS = np.array([[40, 90, 230], [40, 175, 90], [230, 50, 40]], float)


def speed_colour(w: float, w_hover: float, w_max: float) -> tuple[int, int, int]:
    """A rotor's colour at speed w (see _STOPS)."""
    if w <= w_hover:
        x, a, b = max(w, 0.0) / w_hover, _STOPS[0], _STOPS[1]
    else:
        x, a, b = min((w - w_hover) / (w_max - w_hover), 1.0), _STOPS[1], _STOPS[2]
    c = a + x * (b - a)
    return int(c[0]), int(c[1]), int(c[2])


class Camera:
    """A pinhole camera looking at `target` from `azimuth`/`elevation` [deg] at `distance` [m],
    world z up; `project` maps (..., 3) world points to (..., 2) pixels and their depth."""

    def __init__(self, target, distance: float, size: tuple[int, int], azimuth: float = -125.0,
                 elevation: float = 28.0, fov_deg: float = 40.0):
        self.size = size
        az, el = np.radians(azimuth), np.radians(elevation)
        back = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        self.target = np.asarray(target, dtype=float)
        self.eye = self.target + distance * back
        fwd = -back
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        self.rot = np.stack([right, -up, fwd])  # camera x right, y down, z forward
        self.f = 0.5 * size[0] / np.tan(np.radians(fov_deg) / 2)

    def project(self, p) -> tuple[np.ndarray, np.ndarray]:
        c = (np.asarray(p, dtype=float) - self.eye) @ self.rot.T
        z = np.maximum(c[..., 2], 1e-3)
        uv = np.stack([self.f * c[..., 0] / z + 0.5 * self.size[0],
                       self.f * c[..., 1] / z + 0.5 * self.size[1]], axis=-1)
        return uv, c[..., 2]


def frame_box(lo, hi, size, margin: float = 0.08) -> Camera:
    """A camera (default angles) at the distance that fits the box [lo, hi] into the image."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    target = 0.5 * (np.asarray(lo) + np.asarray(hi)) * [1, 1, 0.6]
    dist = 2.0 * np.linalg.norm(np.asarray(hi) - lo)
    for _ in range(4):  # the extent scales about as 1 / distance
        cam = Camera(target, dist, size)
        uv, _ = cam.project(corners)
        ext = np.max(np.abs(uv - 0.5 * np.asarray(size)) / (0.5 * np.asarray(size) * (1 - margin)))
        dist *= ext
    return Camera(target, dist, size)


def _circle(n: int = 20) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=1)


class FrameRenderer:
    """Draws frames of one task (see the module docstring)."""

    def __init__(self, core, size: tuple[int, int] = (640, 480)):
        from PIL import ImageFont

        w, h = (int(v) for v in size)
        if w < 64 or h < 48:
            raise ValueError(f"render_size must be at least (64, 48) pixels, got {size!r}")
        self.size = (w, h)
        self.core = core
        self.params = core.params
        self.task = core.task
        ref = core.task.reference
        span = ref.duration if np.isfinite(ref.duration) else ref.start_span
        self.ref_path = ref.sample(np.linspace(0.0, max(span, 1e-3), 600)).pos
        lo, hi = self.ref_path.min(axis=0), self.ref_path.max(axis=0)
        lo = np.minimum(lo, [lo[0], lo[1], 0.0]) - 0.6
        hi = np.maximum(hi, [hi[0], hi[1], 1.0]) + 0.6
        s = SUPERSAMPLE
        self.cam = frame_box(lo, hi, (w * s, h * s))
        self.grid_lo, self.grid_hi = np.floor(lo[:2] - 1.0), np.ceil(hi[:2] + 1.0)
        starts = getattr(ref, "starts", None)
        self.waypoints = ref.sample(np.asarray(starts[1:])).pos if starts is not None else None
        self.pad = (self.waypoints[-1] * [1, 1, 0] if self.waypoints is not None
                    and self.task.start_on_ground else None)
        self.font = ImageFont.load_default(size=max(10, h // 32))
        self.small = ImageFont.load_default(size=max(9, h // 40))
        self.disc = _circle() * PROP_RADIUS
        self.arms = self.params.rotor_positions
        self._static = None
        self._texts: dict = {}

    # ---- drawing helpers on the 2x canvas
    def _line(self, draw, pts, colour, width):
        uv, _ = self.cam.project(pts)
        draw.line(uv.ravel().tolist(), fill=colour, width=int(width * SUPERSAMPLE),
                  joint="curve")

    def _static_scene(self):
        from PIL import Image, ImageDraw

        s = SUPERSAMPLE
        img = Image.new("RGB", (self.size[0] * s, self.size[1] * s), BACKGROUND)
        d = ImageDraw.Draw(img)
        (x0, y0), (x1, y1) = self.grid_lo, self.grid_hi
        corners = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float)
        d.polygon(self.cam.project(corners)[0].ravel().tolist(), fill=GROUND)
        for x in np.arange(x0, x1 + 0.5):
            self._line(d, [[x, y0, 0], [x, y1, 0]], GRID, 1)
        for y in np.arange(y0, y1 + 0.5):
            self._line(d, [[x0, y, 0], [x1, y, 0]], GRID, 1)
        for axis, colour in ((0, (200, 60, 60)), (1, (60, 160, 60)), (2, (60, 90, 210))):
            tip = np.zeros(3)
            tip[axis] = 0.5
            self._line(d, [np.zeros(3), tip], colour, 2)
        if self.pad is not None:
            sq = self.pad + 0.2 * np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
            d.polygon(self.cam.project(sq)[0].ravel().tolist(), fill=(250, 250, 250),
                      outline=(120, 120, 120))
        self._line(d, self.ref_path, REFERENCE, 3)
        if self.waypoints is not None:
            uv, _ = self.cam.project(self.waypoints)
            r = 4 * s
            for u, v in uv.tolist():
                d.ellipse([u - r, v - r, u + r, v + r], fill=(30, 120, 230))
        return img

    def _vehicle(self, cam, pos, rot, w, shadow=True) -> list:
        """The vehicle as drawing operations in `cam`'s pixels, back to front: its shadow on
        the ground, the arms, the rotor discs (far ones first), the nose. Each is (kind,
        points (k, 2), fill, outline, width)."""
        s = SUPERSAMPLE
        tips = pos + self.arms @ rot.T
        ops = []
        if shadow and pos[2] > -0.01:
            uv, _ = cam.project(tips * [1, 1, 0])
            ops += [("line", uv[[0, 2]], SHADOW, None, 3 * s),
                    ("line", uv[[1, 3]], SHADOW, None, 3 * s)]
        uv, depth = cam.project(tips)
        ops += [("line", uv[[0, 2]], (60, 60, 70), None, 3 * s),
                ("line", uv[[1, 3]], (60, 60, 70), None, 3 * s)]
        w_h, w_max = self.params.hover_rotor_speed, self.params.omega_max
        for k in np.argsort(-depth):
            ruv, _ = cam.project(tips[k] + self.disc @ rot.T)
            c = speed_colour(w[k], w_h, w_max)
            ops.append(("polygon", ruv, c + (110,), c + (255,), s))
        nose = pos + rot @ np.array([1.4 * self.params.arm_length, 0.0, 0.0])
        ops.append(("line", cam.project(np.stack([pos, nose]))[0], (250, 190, 0), None, 2 * s))
        return ops

    @staticmethod
    def _draw(d, ops, offset=(0.0, 0.0)) -> None:
        off = np.asarray(offset, dtype=float)
        for kind, pts, fill, outline, width in ops:
            xy = (pts - off).ravel().tolist()
            if kind == "line":
                d.line(xy, fill=fill, width=int(width))
            else:
                d.polygon(xy, fill=fill, outline=outline, width=int(width))

    def frame(self, trail: np.ndarray, info: dict) -> np.ndarray:
        """The frame (H, W, 3) uint8 of vehicle info["i"], with the path `trail` flown."""
        from PIL import ImageDraw

        s = SUPERSAMPLE
        if self._static is None:
            self._static = self._static_scene()  # 2x
            self._static_1x = self._static.reduce(s)
        img = self._static_1x.copy()
        x = self.core.state[info["i"]]
        pos, rot, w = x[POS], quat_to_rotmat(x[QUAT])[0], x[ROTOR]
        trail_uv = self.cam.project(trail)[0] if len(trail) > 1 else None
        if trail_uv is not None:
            ImageDraw.Draw(img).line((trail_uv / s).ravel().tolist(), fill=TRAIL, width=2)
        # the vehicle, antialiased: drawn at 2x on a patch of the 2x scene around it (with the
        # trail under it), averaged down and pasted in
        ops = self._vehicle(self.cam, pos, rot, w)
        pts = np.vstack([op[1] for op in ops])
        full = np.array(self._static.size)
        lo = np.clip(np.floor((pts.min(axis=0) - 8) / (2 * s)) * 2 * s, 0, full)
        hi = np.clip(np.ceil((pts.max(axis=0) + 8) / (2 * s)) * 2 * s, 0, full)
        if np.all(hi - lo >= 2 * s):
            box = (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1]))
            patch = self._static.crop(box)
            d = ImageDraw.Draw(patch, "RGBA")
            if trail_uv is not None:
                d.line((trail_uv - lo).ravel().tolist(), fill=TRAIL, width=2 * s)
            self._draw(d, ops, lo)
            img.paste(patch.reduce(s), (box[0] // s, box[1] // s))
        self._inset(img, pos, rot, w)
        self._overlay(img, info, w)
        return np.asarray(img)

    def _inset(self, img, pos, rot, w):
        """A close-up that follows the vehicle, top right."""
        from PIL import Image, ImageDraw

        iw, ih = self.size[0] // 4, self.size[1] // 4
        s = SUPERSAMPLE
        cam = Camera(pos, 1.1, (iw * s, ih * s), elevation=25.0)
        sub = Image.new("RGB", (iw * s, ih * s), (250, 250, 252))
        d = ImageDraw.Draw(sub, "RGBA")
        if pos[2] < 1.5:  # the ground line under it, for height
            guv, _ = cam.project(np.array([[pos[0] - 2, pos[1], 0], [pos[0] + 2, pos[1], 0]]))
            d.line(guv.ravel().tolist(), fill=GRID, width=s)
        self._draw(d, self._vehicle(cam, pos, rot, w, shadow=False))
        x0 = self.size[0] - iw - 8
        img.paste(sub.reduce(s), (x0, 8))
        ImageDraw.Draw(img).rectangle([x0, 8, x0 + iw - 1, 8 + ih - 1], outline=(150, 150, 160))

    def _overlay(self, img, info, w):
        from PIL import ImageDraw

        d = ImageDraw.Draw(img)
        names = self.task.reference.phase_names
        phase = names[min(int(info["phase"]), len(names) - 1)]
        lines = [f"{self.task.name}   t = {info['t']:6.2f} s",
                 f"position error {info['pos_err'] * 100:6.1f} cm",
                 f"phase: {phase}"]
        y = 8
        for line in lines:
            self._text(img, (10, y), line, self.font)
            y += int(self.font.size * 1.35)
        # rotor speed bars, bottom left
        w_h, w_max = self.params.hover_rotor_speed, self.params.omega_max
        bw, bh, x0, y0 = 10, self.size[1] // 8, 10, self.size[1] - 10
        for k in range(4):
            hgt = int(bh * min(max(w[k] / w_max, 0.0), 1.0))
            xk = x0 + k * (bw + 4)
            d.rectangle([xk, y0 - bh, xk + bw, y0], outline=(170, 170, 180))
            if hgt > 0:
                d.rectangle([xk, y0 - hgt, xk + bw, y0], fill=speed_colour(w[k], w_h, w_max))
        self._text(img, (x0 + 4 * (bw + 4) + 4, y0 - self.small.size - 2), "rotor speeds",
                   self.small)

    def _text(self, img, xy, text: str, font) -> None:
        """Text in TEXT colour, each string rasterised once (a FreeType line costs 0.2 ms)."""
        key = (text, font.size)
        mask = self._texts.get(key)
        if mask is None:
            if len(self._texts) > 512:
                self._texts.clear()
            mask = self._texts[key] = font.getmask(text, mode="L")
        from PIL import Image

        glyphs = Image.frombytes("L", mask.size, bytes(mask))
        img.paste(TEXT, (xy[0], xy[1], xy[0] + mask.size[0], xy[1] + mask.size[1]), glyphs)


def display_available() -> bool:
    """Whether a window can open (Linux: an X or Wayland display is set)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


@contextlib.contextmanager
def _viewer_on_path():
    """The rerun viewer installed beside this Python (a venv's bin/) on PATH while it is
    spawned (rerun looks it up on PATH, which an unactivated venv does not have)."""
    here = str(Path(sys.executable).parent)
    old = os.environ.get("PATH", "")
    if shutil.which("rerun") is None and shutil.which("rerun", path=here):
        os.environ["PATH"] = here + os.pathsep + old
    try:
        yield
    finally:
        os.environ["PATH"] = old


class EpisodeView:
    """Vehicle i of a core, followed through its episodes and rendered (module docstring)."""

    def __init__(self, core, i: int, mode: str, size: tuple[int, int] = (640, 480)):
        self.core, self.i, self.mode = core, int(i), mode
        self.renderer = FrameRenderer(core, size) if mode == "rgb_array" else None
        self.trail = np.empty((TRAIL_MAX, 3))
        self.k = 0
        self.live = None  # the rerun stream of "human"
        self._live_failed = False

    def restart(self) -> None:
        self.k = 0
        self._add_point()
        if self.mode == "human":
            self._live_start()

    def _add_point(self) -> None:
        if self.k == TRAIL_MAX:  # keep the latest half
            self.trail[:TRAIL_MAX // 2] = self.trail[TRAIL_MAX // 2:]
            self.k = TRAIL_MAX // 2
        self.trail[self.k] = self.core.state[self.i, POS]
        self.k += 1

    def advance(self, restarted: bool = False) -> None:
        if restarted:
            self.restart()
            return
        self._add_point()
        if self.live is not None:
            self._live_step()

    def info(self) -> dict:
        core, i = self.core, self.i
        ref_pos, phase = core.reference_now(i)
        err = float(np.linalg.norm(core.state[i, POS] - ref_pos))
        return {"i": i, "t": float(core.t[i]), "pos_err": err, "phase": phase}

    def render(self):
        if self.renderer is None:
            return None
        return self.renderer.frame(self.trail[:self.k], self.info())

    # ---- "human": a live rerun viewer
    def _live_start(self) -> None:
        if self._live_failed:
            return
        if self.live is None:
            if not display_available():
                self._live_fail("no display (DISPLAY and WAYLAND_DISPLAY are unset)")
                return
            try:
                import rerun as rr

                from .recording import blueprint, log_scene

                self.live = rr.RecordingStream("quad_env live")
                with _viewer_on_path():
                    self.live.spawn(default_blueprint=blueprint())
                log_scene(self.live, self.core.params, self.core.task.reference,
                          self.core.task.duration_s)
            except Exception as exc:  # noqa: BLE001  (any failure to start: warn, run on)
                self.live = None
                self._live_fail(f"the rerun viewer did not start ({exc})")
                return
        self._live_step()

    def _live_fail(self, why: str) -> None:
        self._live_failed = True
        warnings.warn(f"render_mode='human': {why}; the episode runs on without rendering "
                      "(use render_mode='rgb_array' for frames, or quad_env.envs.recording for "
                      ".rrd files)", stacklevel=4)

    def _live_step(self) -> None:
        import rerun as rr

        from .recording import log_state

        info = self.info()
        rec = self.live
        rec.set_time("sim_time", duration=info["t"])
        log_state(rec, self.core.params, self.core.state[self.i], info["pos_err"],
                  self.trail[:self.k])
        rec.log("phase", rr.TextLog(self.core.task.reference.phase_names[info["phase"]]))

    def close(self) -> None:
        if self.live is not None:
            try:
                self.live.flush()
                self.live.disconnect()
            except Exception:  # noqa: BLE001
                pass
            self.live = None
