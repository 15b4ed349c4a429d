"""Evaluation outputs: per-episode rows, summary statistics, results.json/csv, a Markdown table."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from quad_env.files import write_atomic
from quad_env.registration import ENVS
from quad_env.envs.profiles import PROFILES

CSV_COLUMNS = ("agent", "env_id", "profile", "vehicle", "seed", "success", "pos_rmse",
               "max_pos_err", "max_heading_err_deg", "touchdown_speed", "energy_wh",
               "battery_fraction", "return", "steps", "terminated")
METRICS = ("success", "pos_rmse", "max_pos_err", "max_heading_err_deg", "touchdown_speed",
           "energy_wh", "battery_fraction", "return", "steps")


def episode_row(agent: str, env_id: str, profile: str, vehicle: str, ep: dict) -> dict:
    """One CSV row from an episode summary (touchdown_speed None where it does not apply)."""
    has_td = ENVS.get(env_id, ("",))[0] == "maneuver" and ep["has_touchdown"]
    return {"agent": agent, "env_id": env_id, "profile": profile, "vehicle": vehicle,
            "seed": ep["seed"], "success": bool(ep["is_success"]),
            "pos_rmse": ep["pos_rmse"], "max_pos_err": ep["max_pos_err"],
            "max_heading_err_deg": ep["max_heading_err_deg"],
            "touchdown_speed": ep["touchdown_speed_final"] if has_td else None,
            "energy_wh": ep["energy_wh"], "battery_fraction": ep["battery_fraction"],
            "return": ep["episode_return"], "steps": int(ep["episode_steps"]),
            "terminated": bool(ep["terminated"])}


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate, `successes` of `n` episodes (95 % for
    z = 1.96): unlike mean +/- 2 standard errors it stays inside [0, 1] and is not empty at
    0 or n successes."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, center - half), min(1.0, center + half)


def summarize(rows: list[dict]) -> list[dict]:
    """Mean and standard deviation per (agent, env, profile) over episodes, and the success
    rate's 95 % interval (`success_ci95`)."""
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
        s["success_ci95"] = list(wilson_interval(sum(bool(r["success"]) for r in rs), len(rs)))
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
    head = ("| env | profile | agent | episodes | success (95 % interval) | pos RMSE [m] | "
            "max err [m] | heading err [deg] | touchdown [m/s] | energy [Wh] | return |")
    lines = [head, "|" + "---|" * 11]
    for s in sorted(summary, key=lambda s: (s["env_id"], s["profile"], s["agent"])):
        td = "-" if s.get("touchdown_speed_mean") is None else (
            f"{s['touchdown_speed_mean']:.4f} (max {s['touchdown_speed_max']:.4f})")
        deterministic = PROFILES[s["profile"]].is_deterministic
        episodes = f"{s['episodes']}" + (" (deterministic)" if s["episodes"] == 1
                                          and deterministic else "")
        success = f"{100 * s['success_mean']:.0f} %"
        if not deterministic:  # (one episode of a deterministic profile is all of them)
            lo, hi = s["success_ci95"]
            success += f" ({100 * lo:.0f}-{100 * hi:.0f})"
        lines.append(f"| {s['env_id'].split('/')[-1]} | {s['profile']} | {s['agent']} | "
                     f"{episodes} | {success} | "
                     f"{_fmt(s, 'pos_rmse', 4)} | {_fmt(s, 'max_pos_err', 3)} | "
                     f"{_fmt(s, 'max_heading_err_deg', 2)} | {td} | {_fmt(s, 'energy_wh', 3)} | "
                     f"{_fmt(s, 'return', 0)} |")
    return "\n".join(lines) + "\n"


def write_results(out: Path, rows: list[dict], summary: list[dict], meta: dict) -> None:
    """results.json, results.csv and summary.md in `out`, each replaced atomically."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(
        {"meta": meta, "summary": summary, "episodes": rows}, indent=2))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in CSV_COLUMNS})
    write_atomic(out / "results.csv", buf.getvalue())
    write_atomic(out / "summary.md", f"# quad_env evaluation\n\n{meta['date']} on "
                  f"{meta['machine']}; command: `{meta['command']}`\n\n" + markdown_table(summary))
