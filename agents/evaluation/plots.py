"""The per-task plots of an evaluation: paths, errors and rotor speeds of each agent."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quad_env.tasks.tasks import TASKS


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
