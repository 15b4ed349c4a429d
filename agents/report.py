"""Evaluation outputs: per-episode rows, summary statistics, results.json/csv, a Markdown table
and the per-task plots."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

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
    return f"{mean * scale:.{digits}f} ± {std * scale:.{digits}f}"


def markdown_table(summary: list[dict]) -> str:
    head = ("| env | profile | agent | episodes | success | pos RMSE [m] | max err [m] | "
            "heading err [deg] | touchdown [m/s] | energy [Wh] | return |")
    lines = [head, "|" + "---|" * 11]
    for s in sorted(summary, key=lambda s: (s["env_id"], s["profile"], s["agent"])):
        td = "-" if s.get("touchdown_speed_mean") is None else (
            f"{s['touchdown_speed_mean']:.4f} (max {s['touchdown_speed_max']:.4f})")
        lines.append(f"| {s['env_id'].split('/')[-1]} | {s['profile']} | {s['agent']} | "
                     f"{s['episodes']} | {100 * s['success_mean']:.0f} % | "
                     f"{_fmt(s, 'pos_rmse', 4)} | {_fmt(s, 'max_pos_err', 3)} | "
                     f"{_fmt(s, 'max_heading_err_deg', 2)} | {td} | {_fmt(s, 'energy_wh', 3)} | "
                     f"{_fmt(s, 'return', 0)} |")
    return "\n".join(lines) + "\n"


def write_results(out: Path, rows: list[dict], summary: list[dict], meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(
        {"meta": meta, "summary": summary, "episodes": rows}, indent=2))
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in CSV_COLUMNS})
    (out / "summary.md").write_text(
        f"# quad_env evaluation\n\n{meta['date']} on {meta['machine']}; command: "
        f"`{meta['command']}`\n\n" + markdown_table(summary))


def tolerance(task_name: str) -> float:
    """The position tolerance drawn on the error plots [m]."""
    task = TASKS[task_name]
    return float(getattr(task, "pos_tol", getattr(task, "radial_tol",
                                                  getattr(task, "line_tol", 0.1))))


def plot_task(path: Path, env_id: str, profile: str, logs: dict, reference, task_name: str,
              w_max: float) -> Path:
    """3D path vs reference, position error vs time with the bound, rotor speeds (commanded
    dashed, actual solid) per agent; `logs` maps agent name to EpisodeLog arrays."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(logs)
    fig = plt.figure(figsize=(13, 4.2 + 2.2 * ((n + 1) // 2)))
    grid = fig.add_gridspec(2 + (n + 1) // 2, 2, height_ratios=[3, 2] + [1.6] * ((n + 1) // 2))
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    t_end = max(a["t"][-1] for a in logs.values())
    ref = reference.sample(np.linspace(0.0, t_end, 600))
    ax3.plot(*ref.pos.T, "k--", lw=1, label="reference")
    for name, a in logs.items():
        ax3.plot(*a["pos_w"].T, lw=1.2, label=name)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7, loc="upper left")
    ax3.set_title(f"{env_id} ({profile}): path")
    axt = fig.add_subplot(grid[0, 1])
    ax3d_top = axt
    ax3d_top.plot(ref.pos[:, 0], ref.pos[:, 1], "k--", lw=1)
    for name, a in logs.items():
        ax3d_top.plot(a["pos_w"][:, 0], a["pos_w"][:, 1], lw=1.2, label=name)
    ax3d_top.set_aspect("equal", adjustable="datalim")
    ax3d_top.set_xlabel("x [m]")
    ax3d_top.set_ylabel("y [m]")
    ax3d_top.set_title("top view")
    axe = fig.add_subplot(grid[1, :])
    for name, a in logs.items():
        axe.semilogy(a["t"], np.maximum(a["pos_err"], 1e-6), lw=1, label=name)
    tol = tolerance(task_name)
    axe.axhline(tol, color="r", ls=":", lw=1.5, label=f"success bound {tol} m")
    axe.set_xlabel("t [s]")
    axe.set_ylabel("|position error| [m]")
    axe.legend(fontsize=7, ncol=3)
    for k, (name, a) in enumerate(logs.items()):
        ax = fig.add_subplot(grid[2 + k // 2, k % 2])
        for r in range(4):
            line, = ax.plot(a["t"], a["rotor_speed"][:, r], lw=0.8, label=f"rotor {r + 1}")
            ax.plot(a["t"][1:], a["rotor_cmd"][1:, r], ls="--", lw=0.6, color=line.get_color())
        ax.axhline(w_max, color="r", ls=":", lw=1)
        ax.set_title(f"{name}: rotor speeds (solid actual, dashed commanded)", fontsize=9)
        ax.set_ylabel("rad/s")
        if k == 0:
            ax.legend(fontsize=6, ncol=4)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
