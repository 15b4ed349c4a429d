"""Evaluation outputs: per-episode rows, summary statistics, results.json/csv, a Markdown table
and the per-task plots."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from quad_env.envs.profiles import PROFILES
from quad_env.tasks.tasks import TASKS

CSV_COLUMNS = ("agent", "env_id", "profile", "vehicle", "seed", "success", "pos_rmse",
               "max_pos_err", "max_heading_err_deg", "touchdown_speed", "energy_wh",
               "battery_fraction", "return", "steps", "terminated")
METRICS = ("success", "pos_rmse", "max_pos_err", "max_heading_err_deg", "touchdown_speed",
           "energy_wh", "battery_fraction", "return", "steps")


def episode_row(agent: str, env_id: str, profile: str, vehicle: str, ep: dict) -> dict:
    """One CSV row from an episode summary (touchdown_speed None where it does not apply)."""
    has_td = env_id.endswith("Maneuver-v0") and ep["has_touchdown"]
    return {"agent": agent, "env_id": env_id, "profile": profile, "vehicle": vehicle,
            "seed": ep["seed"], "success": bool(ep["is_success"]),
            "pos_rmse": ep["pos_rmse"], "max_pos_err": ep["max_pos_err"],
            "max_heading_err_deg": ep["max_heading_err_deg"],
            "touchdown_speed": ep["touchdown_speed_final"] if has_td else None,
            "energy_wh": ep["energy_wh"], "battery_fraction": ep["battery_fraction"],
            "return": ep["episode_return"], "steps": int(ep["episode_steps"]),
            "terminated": bool(ep["terminated"])}


def summarize(rows: list[dict]) -> list[dict]:
    """Mean and standard deviation per (agent, env, profile) over episodes."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["agent"], r["env_id"], r["profile"]), []).append(r)
    out = []
    for (agent, env_id, profile), rs in groups.items():
        s = {"agent": agent, "env_id": env_id, "profile": profile, "episodes": len(rs)}
        for m in METRICS:
            vals = np.array([r[m] for r in rs if r[m] is not None], dtype=float)
            s[m + "_mean"] = float(vals.mean()) if vals.size else None
            s[m + "_std"] = float(vals.std()) if vals.size else None
            if m == "touchdown_speed" and vals.size:
                s["touchdown_speed_max"] = float(vals.max())
                s["touchdowns"] = int(vals.size)
        out.append(s)
    return out


def _fmt(s, m, digits=3, scale=1.0):
    mean, std = s.get(m + "_mean"), s.get(m + "_std")
    if mean is None:
        return "-"
    if s["episodes"] == 1:
        return f"{mean * scale:.{digits}f}"
    return f"{mean * scale:.{digits}f} ± {std * scale:.{digits}f}"


def markdown_table(summary: list[dict]) -> str:
    head = ("| env | profile | agent | episodes | success | pos RMSE [m] | max err [m] | "
            "heading err [deg] | touchdown [m/s] | energy [Wh] | return |")
    lines = [head, "|" + "---|" * 11]
    for s in sorted(summary, key=lambda s: (s["env_id"], s["profile"], s["agent"])):
        td = "-" if s.get("touchdown_speed_mean") is None else (
            f"{s['touchdown_speed_mean']:.4f} (max {s['touchdown_speed_max']:.4f})")
        episodes = f"{s['episodes']}" + (" (deterministic)" if s["episodes"] == 1
                                          and PROFILES[s["profile"]].is_deterministic else "")
        lines.append(f"| {s['env_id'].split('/')[-1]} | {s['profile']} | {s['agent']} | "
                     f"{episodes} | {100 * s['success_mean']:.0f} % | "
                     f"{_fmt(s, 'pos_rmse', 4)} | {_fmt(s, 'max_pos_err', 3)} | "
                     f"{_fmt(s, 'max_heading_err_deg', 2)} | {td} | {_fmt(s, 'energy_wh', 3)} | "
                     f"{_fmt(s, 'return', 0)} |")
    return "\n".join(lines) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    """Write `text` to `path` through a temporary file, so a reader never sees half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_results(out: Path, rows: list[dict], summary: list[dict], meta: dict) -> None:
    """results.json, results.csv and summary.md in `out`, each replaced atomically."""
    out.mkdir(parents=True, exist_ok=True)
    _write_atomic(out / "results.json", json.dumps(
        {"meta": meta, "summary": summary, "episodes": rows}, indent=2))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in CSV_COLUMNS})
    _write_atomic(out / "results.csv", buf.getvalue())
    _write_atomic(out / "summary.md", f"# quad_env evaluation\n\n{meta['date']} on "
                  f"{meta['machine']}; command: `{meta['command']}`\n\n" + markdown_table(summary))


def tolerance(task_name: str) -> float:
    """The position tolerance drawn on the error plots [m]."""
    task = TASKS[task_name]
    return float(getattr(task, "pos_tol", getattr(task, "radial_tol",
                                                  getattr(task, "line_tol", 0.1))))


# a run whose error passes this is shown clipped at the view's edge and marked (it crashed)
OFF_VIEW_M = 1.0


def _view_limits(ref_xy: np.ndarray, paths: list[np.ndarray], pad: float = 0.3):
    """x and y limits around the reference and the paths that stay near it."""
    pts = [ref_xy] + [p for p in paths if len(p)]
    lo = np.min([p.min(axis=0) for p in pts], axis=0) - pad
    hi = np.max([p.max(axis=0) for p in pts], axis=0) + pad
    half = 0.5 * max(hi - lo)  # equal scales
    mid = 0.5 * (lo + hi)
    return (mid[0] - half, mid[0] + half), (mid[1] - half, mid[1] + half)


def plot_task(path: Path, env_id: str, profile: str, logs: dict, reference, task_name: str,
              params) -> Path:
    """One figure per task and profile, `logs` mapping agent name to EpisodeLog arrays: the path
    in 3D and from above against the reference, the position error against time with the
    success bound, and each agent's rotor speeds (the mean of the four, the band between the
    slowest and the fastest, the commanded mean, omega_max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patches
    import matplotlib.pyplot as plt

    names = list(logs)
    colours = {n: f"C{k}" for k, n in enumerate(names)}
    styles = {n: ("--" if n in ("feedforward", "feedback") else "-") for n in names}
    n_rot = (len(names) + 1) // 2
    fig = plt.figure(figsize=(13, 9.0 + 2.3 * n_rot))
    grid = fig.add_gridspec(3 + n_rot, 2, height_ratios=[4.6, 0.15, 2.6] + [1.9] * n_rot,
                            hspace=0.45, wspace=0.2, top=0.95, bottom=0.07)
    t_end = max(a["t"][-1] for a in logs.values())
    ref = reference.sample(np.linspace(0.0, t_end, 600))
    near = {n: a["pos_err"].max() < OFF_VIEW_M for n, a in logs.items()}
    fig.suptitle(f"{env_id}, profile {profile}: one episode per agent (seed of the first)",
                 fontsize=12, y=0.985)

    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    ax3.plot(*ref.pos.T, color="k", ls=":", lw=1.5)
    for n, a in logs.items():
        p = a["pos_w"] if near[n] else a["pos_w"][a["pos_err"] < OFF_VIEW_M]
        ax3.plot(*p.T, color=colours[n], ls=styles[n], lw=1.3)
    (x0, x1), (y0, y1) = _view_limits(ref.pos[:, :2], [a["pos_w"][:, :2] for n, a in logs.items()
                                                        if near[n]])
    ax3.set(xlim=(x0, x1), ylim=(y0, y1), xlabel="x [m]", ylabel="y [m]", zlabel="z [m]",
            title="path")
    ax3.set_zlim(0.0, max(1.3, ref.pos[:, 2].max() + 0.3))

    axt = fig.add_subplot(grid[0, 1])
    axt.plot(ref.pos[:, 0], ref.pos[:, 1], color="k", ls=":", lw=1.5)
    for n, a in logs.items():
        xy = a["pos_w"][:, :2]
        if near[n]:
            axt.plot(xy[:, 0], xy[:, 1], color=colours[n], ls=styles[n], lw=1.3)
        else:  # drawn up to where it leaves the view, its exit marked
            inside = np.flatnonzero(a["pos_err"] >= OFF_VIEW_M)
            stop = inside[0] if inside.size else len(xy)
            axt.plot(xy[:stop, 0], xy[:stop, 1], color=colours[n], ls=styles[n], lw=1.3)
            axt.plot(*np.clip(xy[stop - 1], (x0, y0), (x1, y1)), "x", color=colours[n], ms=9,
                     mew=2)
    axt.set(xlim=(x0, x1), ylim=(y0, y1), xlabel="x [m]", ylabel="y [m]",
            title="from above (x: leaves the view, error above 1 m)")
    axt.set_aspect("equal")
    axt.grid(alpha=0.3)

    # one legend for the paths, in a row of its own
    handles = [plt.Line2D([], [], color="k", ls=":", lw=1.5, label="reference")]
    handles += [plt.Line2D([], [], color=colours[n], ls=styles[n], lw=1.5,
                           label=n + ("" if near[n] else " (leaves the view)")) for n in names]
    axl = fig.add_subplot(grid[1, :])
    axl.axis("off")
    axl.legend(handles=handles, loc="center", ncol=len(handles), frameon=False, fontsize=9)

    axe = fig.add_subplot(grid[2, :])
    floor = 1e-9
    for n, a in logs.items():
        axe.semilogy(a["t"], np.maximum(a["pos_err"], floor), color=colours[n], ls=styles[n],
                     lw=1.1, label=n)
    tol = tolerance(task_name)
    axe.axhline(tol, color="r", ls="-.", lw=1.2)
    axe.text(t_end, tol * 1.15, f"success bound {tol} m", color="r", ha="right", va="bottom",
             fontsize=8)
    top = max(max(float(np.max(a["pos_err"])) for a in logs.values()) * 2, tol * 5)
    axe.set(xlabel="t [s]", ylabel="|position error| [m]", xlim=(0, t_end),
            ylim=(floor / 2, min(top, 50.0)),
            title=f"position error (values below {floor:g} m drawn at {floor:g})")
    axe.grid(alpha=0.3, which="major", axis="y")  # (colours: the legend above)

    w_max = params.omega_max
    for k, (n, a) in enumerate(logs.items()):
        ax = fig.add_subplot(grid[3 + k // 2, k % 2])
        w, t = a["rotor_speed"], a["t"]
        ax.plot(t[1:], np.clip(a["rotor_cmd"][1:], 0, w_max).mean(axis=1), color="0.55",
                lw=0.5, alpha=0.8, label="commanded (mean of 4)")
        ax.fill_between(t, w.min(axis=1), w.max(axis=1), color=colours[n], alpha=0.35, lw=0,
                        label="actual: slowest to fastest rotor")
        ax.plot(t, w.mean(axis=1), color=colours[n], lw=1.2, label="actual: mean of 4")
        ax.axhline(w_max, color="r", ls="-.", lw=1)
        ax.axhline(params.hover_rotor_speed, color="0.3", ls=":", lw=1)
        ax.text(t_end, w_max, "omega_max", color="r", ha="right", va="top", fontsize=7)
        ax.text(t_end, params.hover_rotor_speed, "hover", color="0.3", ha="right",
                va="bottom", fontsize=7)
        ax.set(ylim=(0, w_max * 1.05), xlim=(0, t_end), ylabel="rotor speed [rad/s]",
               xlabel="t [s]")
        ended = f" (episode ended at {t[-1]:.1f} s)" if t[-1] < t_end - 1e-9 else ""
        ax.set_title(f"{n}: rotor speeds{ended}", fontsize=9)
    fig.legend(handles=[
        plt.Line2D([], [], color="0.55", lw=0.8, label="commanded (mean of the 4 rotors)"),
        matplotlib.patches.Patch(color="0.6", alpha=0.5, label="actual: slowest to fastest rotor"),
        plt.Line2D([], [], color="0.2", lw=1.2, label="actual: mean of the 4 (agent's colour)"),
        plt.Line2D([], [], color="r", ls="-.", lw=1, label="omega_max"),
        plt.Line2D([], [], color="0.3", ls=":", lw=1, label="hover speed")],
        loc="lower center", ncol=5, frameon=False, fontsize=8, bbox_to_anchor=(0.5, 0.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path
