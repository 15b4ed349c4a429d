"""Seed and hyperparameter sweeps on Ray Tune: each trial is one `agents.training.train` run.

`sweep.py` is the command line; everything here is importable without Ray (Ray is imported only
to run a sweep). A search space is a YAML mapping from config keys (dotted for nested ones, as
`--set` takes them: `policy_kwargs.log_std_init`) to one of

    {choice: [a, b, ...]}     one of the values, drawn per sample
    {grid: [a, b, ...]}       every value, crossed with everything else
    {uniform: [low, high]}    a float drawn uniformly
    {loguniform: [low, high]} a float drawn log-uniformly (low > 0)
    {randint: [low, high]}    an int in [low, high)
    a plain value             fixed for every trial

Every key and every value a spec can produce is checked against the config block of the
algorithm and env (`agents.training.config.validate`) before Ray starts. Seeds are crossed with the
space's samples: `--seeds 0-4 --num-samples 8` is 40 trials.

Each trial writes the run folder that train.py writes (under its trial directory) and reports
every evaluation to Tune: `success` (the mean of the evaluated profiles), `success_<profile>`,
`episode_return`, `pos_rmse`, `timesteps`, `wall_s`, `trial_s` and `node` (the Ray node it ran
on); ASHA stops weak trials on `score`, the success rate with ties broken by the return (as
train.py picks `best/`). Results (`--out`): `results.csv` and `results.md` (one row per
configuration: success over the seeds, RMSE, wall-clock, env steps), `trials.csv` (one row per
trial, its error if it failed), `best.yaml` (the best configuration as a block for `configs/`)
and `trials.png` (every trial's success against wall-clock).

A trial that fails (its node lost, its process killed) is retried once, resuming its run from
its last checkpoint; a second failure is reported in `trials.csv` and the summary.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from agents import interrupts, runs

from . import config as cfg

SPECS = ("choice", "grid", "uniform", "loguniform", "randint")
EXPERIMENT = "sweep"  # Tune's experiment folder inside --out
TRIAL_METRICS = ("success", "episode_return", "pos_rmse", "timesteps", "wall_s", "trial_s")
SCORE_TIE = 1e-7  # returns stay below 1e5: the return only orders trials of equal success


class SweepError(ValueError):
    """A bad flag or search space; the message names it."""


def parse_seeds(text: str) -> list[int]:
    """'0-4' -> [0, 1, 2, 3, 4]; '0,3,7' -> [0, 3, 7]; '5' -> [5]."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)-(\d+)", part)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            if hi < lo:
                raise SweepError(f"--seeds: range {part!r} runs backwards")
            seeds += list(range(lo, hi + 1))
        elif part.isdigit():
            seeds.append(int(part))
        else:
            raise SweepError(f"--seeds must be integers >= 0, a range like 0-4 or a list like "
                             f"0,3,7; got {text!r}")
    if len(set(seeds)) != len(seeds):
        raise SweepError(f"--seeds repeats a seed: {text!r}")
    return seeds


def nest(flat: dict) -> dict:
    """{'a.b': 1} -> {'a': {'b': 1}} (the dotted keys of a search space, as --set takes them)."""
    out: dict = {}
    for key, value in flat.items():
        node = out
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def _candidates(key: str, spec, where: str) -> list:
    """The values a spec can produce that are checked (all choices; a range's two ends)."""
    if not isinstance(spec, dict):
        return [spec]
    if len(spec) != 1 or next(iter(spec)) not in SPECS:
        raise SweepError(f"{where}: key {key!r} must be a value or one of {{{', '.join(SPECS)}: "
                         f"...}}, got {spec!r}")
    kind, arg = next(iter(spec.items()))
    if kind in ("choice", "grid"):
        if not isinstance(arg, list) or not arg:
            raise SweepError(f"{where}: {key!r}: {kind} needs a non-empty list, got {arg!r}")
        return list(arg)
    if (not isinstance(arg, list) or len(arg) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in arg)
            or not arg[0] < arg[1]):
        raise SweepError(f"{where}: {key!r}: {kind} needs [low, high] numbers with low < high, "
                         f"got {arg!r}")
    if kind == "loguniform" and arg[0] <= 0:
        raise SweepError(f"{where}: {key!r}: loguniform needs low > 0, got {arg!r}")
    if kind == "randint":
        if not all(isinstance(v, int) for v in arg):
            raise SweepError(f"{where}: {key!r}: randint needs integer bounds, got {arg!r}")
        return [arg[0], arg[1] - 1]
    return list(arg)


def load_space(path: str | Path | None, algo: str, env_id: str) -> dict:
    """The search space of `path` (None: empty), every key and candidate value checked."""
    if path is None:
        return {}
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"--space {str(path)!r} does not exist")
    try:
        space = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise SweepError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(space, dict) or not all(isinstance(k, str) for k in space):
        raise SweepError(f"{path}: expected a mapping from config keys to specs")
    for key in ("seed", "n_timesteps"):
        if key in space:
            raise SweepError(f"{path}: {key!r} is set by the flags (--seeds, --n-timesteps), "
                             f"not by the space")
    for key, spec in space.items():
        for value in _candidates(key, spec, str(path)):
            try:
                cfg.load(algo, env_id, None, nest({key: value}))
            except cfg.ConfigError as exc:
                raise SweepError(f"{path}: key {key!r} = {value!r} is not a valid config "
                                 f"value: {exc}") from exc
    return space


def to_tune(space: dict) -> dict:
    """The space as Tune's search-space objects (keys as given)."""
    from ray import tune

    out = {}
    for key, spec in space.items():
        if not isinstance(spec, dict):
            out[key] = spec
            continue
        kind, arg = next(iter(spec.items()))
        out[key] = {"choice": lambda a: tune.choice(a), "grid": lambda a: tune.grid_search(a),
                    "uniform": lambda a: tune.uniform(*a),
                    "loguniform": lambda a: tune.loguniform(*a),
                    "randint": lambda a: tune.randint(*a)}[kind](arg)
    return out


def _trial(config: dict, *, algo: str, env_id: str, n_timesteps: int | None,
           runs_root: str) -> None:
    """One Tune trial: a training run in runs/<trial id> reporting every evaluation (see the
    module docstring); a trial restarted by --resume resumes its run from its checkpoint."""
    import ray
    from ray import tune

    from .trainer import train

    t0 = time.time()
    node = ray.get_runtime_context().get_node_id()
    params = dict(config["params"])
    run_dir = Path(runs_root) / tune.get_context().get_trial_id()

    def report(row: dict) -> None:
        # Tune's metric: the success rate, ties broken by the return (as train.py's best/)
        metrics = {"score": row["success"] + row["episode_return"] * SCORE_TIE,
                   "success": row["success"], "episode_return": row["episode_return"],
                   "pos_rmse": row["pos_rmse"], "timesteps": row["timesteps"],
                   "wall_s": row["wall_s"], "trial_s": round(time.time() - t0, 1),
                   "node": node}
        metrics |= {k: v for k, v in row.items() if k.startswith("success_")}
        tune.report(metrics)

    if (run_dir / runs.MODEL).is_file():
        train(resume=run_dir, n_timesteps=n_timesteps, threads=1, progress=False,
              argv=["train.py", "--resume", str(run_dir)], on_eval=report, ray_node=node)
        return
    sets = [f"{k}={json.dumps(v)}" for k, v in params.items()]
    train(algo, env_id, seed=int(config["seed"]), n_timesteps=n_timesteps,
          overrides=nest(params) or None, run_dir=run_dir, threads=1, progress=False,
          argv=["train.py", "--algo", algo, "--env", env_id, "--seed", str(config["seed"])]
          + (["--n-timesteps", str(n_timesteps)] if n_timesteps else [])
          + (["--set", *sets] if sets else []), on_eval=report, ray_node=node)


def run(algo: str, env_id: str, seeds: list[int], space: dict, out: Path, *,
        num_samples: int = 1, n_timesteps: int | None = None, scheduler: str = "none",
        cpus_per_trial: float = 1.0, address: str | None = None, resume: bool = False) -> dict:
    """Run (or resume) the sweep into `out`; returns the summary (see `summarize_trials`)."""
    import ray
    from ray import tune

    from quad_env.threads import available_cpus

    out = out.resolve()
    path = out / EXPERIMENT
    if not resume and path.exists() and any(path.iterdir()):  # (before Ray starts)
        raise SweepError(f"{path} already holds a sweep; pass --resume to continue it "
                         f"or another --out")
    out.mkdir(parents=True, exist_ok=True)
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=available_cpus(), include_dashboard=False, log_to_driver=False)
    interrupts.forward_to_sigint()  # again: ray.init installs its own SIGTERM handler (exit 1)
    block = cfg.load(algo, env_id)
    total = n_timesteps or block["n_timesteps"]
    trainable = tune.with_resources(
        tune.with_parameters(_trial, algo=algo, env_id=env_id, n_timesteps=n_timesteps,
                             runs_root=str(out / "runs")),
        {"cpu": cpus_per_trial})
    sched = None
    if scheduler == "asha":
        from ray.tune.schedulers import ASHAScheduler

        first_eval = block.get("eval", {}).get("freq", max(total // 10, 1))
        sched = ASHAScheduler(time_attr="timesteps", max_t=total,
                              grace_period=max(1, min(int(first_eval), total)),
                              reduction_factor=2)
    t0 = time.time()
    try:
        if resume:
            if not tune.Tuner.can_restore(str(path)):
                raise SweepError(f"--resume: no sweep to continue in {path}")
            tuner = tune.Tuner.restore(str(path), trainable=trainable, resume_unfinished=True,
                                       resume_errored=False, restart_errored=False)
        else:
            tuner = tune.Tuner(
                trainable,
                param_space={"seed": tune.grid_search(seeds), "params": to_tune(space)},
                tune_config=tune.TuneConfig(metric="score", mode="max", scheduler=sched,
                                            num_samples=num_samples),
                run_config=tune.RunConfig(
                    name=EXPERIMENT, storage_path=str(out), verbose=1,
                    failure_config=tune.FailureConfig(max_failures=1, fail_fast=False),
                    # the run folders are written to --out directly (atomic writes, which
                    # Tune's copying of trial folders raced with)
                    sync_config=tune.SyncConfig(sync_artifacts=False)))
        results = tuner.fit()
        # Tune's status and config of every trial (a resumed sweep's ResultGrid drops the
        # config of a trial that errored before the interruption)
        statuses = {t.trial_id: (t.status, t.config, t.run_metadata.num_failures)
                    for t in tune.ExperimentAnalysis(str(path)).trials}
    finally:
        ray.shutdown()
    if n_timesteps:
        block["n_timesteps"] = n_timesteps
    summary = summarize_trials(results, algo, env_id, block, out, statuses)
    summary["wall_clock_s"] = round(time.time() - t0, 1)
    return summary


def _final(result, runs_root: Path, statuses: dict[str, tuple]) -> dict | None:
    """A trial's last reported metrics, its config, and its status: done, stopped (by ASHA),
    error (with the error's last line), or unfinished (interrupted); None if never started."""
    m = result.metrics or {}
    trial_id = m.get("trial_id") or "_".join(Path(result.path).name.split("_")[2:4])
    tune_status, config, failures = statuses.get(trial_id, ("", None, 0))
    config = result.config or config
    if config is None:
        return None
    run = runs_root / trial_id
    meta = run / runs.META
    status = json.loads(meta.read_text()).get("status", "?") if meta.is_file() else "?"
    if result.error or tune_status == "ERROR":
        status = "error"
    elif tune_status != "TERMINATED":
        status = "unfinished"
    row = {"seed": config["seed"], "params": json.dumps(config["params"], sort_keys=True),
           "status": status,
           "error": "" if result.error is None else str(result.error).strip().splitlines()[-1]}
    for k, v in m.items():
        if k in TRIAL_METRICS or k.startswith("success_"):
            row[k] = v
    row["node"] = m.get("node", "")
    row["failures"] = failures
    row["run_dir"] = str(run)
    return row


def summarize_trials(results, algo: str, env_id: str, block: dict, out: Path,
              statuses: dict[str, tuple]) -> dict:
    """Tables per trial and per configuration, the best configuration, the figure;
    `statuses`: Tune's (status, config, failures) of each trial id (status TERMINATED, ERROR,
    or not finished)."""
    trials = [t for t in (_final(r, out / "runs", statuses) for r in results) if t is not None]
    groups: dict[str, list[dict]] = {}
    for t in trials:
        groups.setdefault(t["params"], []).append(t)
    rows = []
    for params, ts in groups.items():
        ok = [t for t in ts if "success" in t]
        row = {"params": params, "trials": len(ts), "errors": sum(t["status"] == "error"
                                                                  for t in ts)}
        keys = {k for t in ok for k in t if k in TRIAL_METRICS or k.startswith("success")}
        for key in sorted(keys):
            vals = np.array([t[key] for t in ok if key in t], float)
            row[key + "_mean"] = float(vals.mean()) if vals.size else math.nan
            row[key + "_std"] = float(vals.std()) if vals.size else math.nan
        rows.append(row)
    rows.sort(key=lambda r: (-np.nan_to_num(r.get("success_mean", -1), nan=-1),
                             -np.nan_to_num(r.get("episode_return_mean", -np.inf),
                                            nan=-np.inf)))
    _write_csv(out / "trials.csv", trials)
    _write_csv(out / "results.csv", rows)
    (out / "results.md").write_text(markdown(rows, algo, env_id))
    best = None
    if rows and "success_mean" in rows[0]:
        best_params = json.loads(rows[0]["params"])
        best = {env_id: cfg.merge(copy.deepcopy(block), nest(best_params))}
        (out / "best.yaml").write_text(f"# best of the sweep in {out}: {rows[0]['trials']} "
                                       f"seeds, mean success {rows[0]['success_mean']:.2f}\n"
                                       + yaml.safe_dump(best, sort_keys=False))
    plot_trials(results, out / "trials.png", f"{algo} {env_id}")
    return {"trials": trials, "configurations": rows, "best": best,
            "unfinished": sum(s not in ("TERMINATED", "ERROR") for s, *_ in statuses.values())}


def _write_csv(path: Path, rows: list[dict]) -> None:
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k != "params", k))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows(rows)
    path.write_text(buf.getvalue())


def markdown(rows: list[dict], algo: str, env_id: str) -> str:
    """One row per configuration (the keys that vary; the fixed ones above the table): success
    over its seeds per profile, RMSE, the trials' wall-clock (setup included), env steps."""
    profiles = sorted({m.group(1) for r in rows for k in r
                       if (m := re.fullmatch(r"success_(.+)_mean", k))})
    params = [json.loads(r["params"]) for r in rows]
    keys = sorted({k for p in params for k in p})
    varying = [k for k in keys if len({json.dumps(p.get(k)) for p in params}) > 1]
    fixed = {k: params[0][k] for k in keys if k not in varying and k in params[0]}

    def cell(r, key, fmt):
        if key + "_mean" not in r or math.isnan(r[key + "_mean"]):
            return "-"
        return f"{fmt(r[key + '_mean'])} ± {fmt(r[key + '_std'])}"

    def pct(v):
        return f"{100 * v:.0f} %"

    head = (["configuration", "trials (errors)", "success"] + [f"success {p}" for p in profiles]
            + ["pos RMSE [m]", "trial wall-clock [s]", "env steps"])
    lines = [f"# sweep: {algo} on {env_id}", ""]
    if fixed:
        lines += [f"Fixed in every trial: `{json.dumps(fixed)}`.", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r, p in zip(rows, params, strict=True):
        label = ", ".join(f"{k}={json.dumps(p.get(k))}" for k in varying) or "(the config)"
        lines.append("| " + " | ".join(
            [label, f"{r['trials']} ({r['errors']})", cell(r, "success", pct)]
            + [cell(r, f"success_{q}", pct) for q in profiles]
            + [cell(r, "pos_rmse", lambda v: f"{v:.4f}"),
               cell(r, "trial_s", lambda v: f"{v:.0f}"),
               cell(r, "timesteps", lambda v: f"{v:,.0f}")]) + " |")
    return "\n".join(lines) + "\n"


def plot_trials(results, path: Path, title: str) -> None:
    """Every trial's success (mean of the profiles) against wall-clock, one colour per
    configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    colours: dict[str, str] = {}
    for r in results:
        df = r.metrics_dataframe
        if df is None or "success" not in df or "trial_s" not in df:
            continue
        key = json.dumps(r.config["params"], sort_keys=True)
        new = key not in colours
        c = colours.setdefault(key, f"C{len(colours) % 10}")
        ax.plot(df["trial_s"], 100 * df["success"], "-o", ms=3, color=c, alpha=0.8,
                label=key if new else None)
    ax.set(xlabel="wall-clock since the trial started [s]", ylabel="success [%] (mean of the "
           "evaluated profiles)", ylim=(-3, 103), title=f"sweep: {title}, every trial")
    ax.grid(alpha=0.3)
    if colours:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=1,
                  frameon=False)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)


def main_print(summary: dict, out: Path) -> None:
    """What sweep.py prints: the table, the errors, the best block."""
    print((out / "results.md").read_text())
    for t in summary["trials"]:
        if t["error"]:
            print(f"trial failed (seed {t['seed']}, {t['params']}): {t['error']}",
                  file=sys.stderr)
        elif t["failures"]:
            print(f"trial failed {t['failures']}x, retried from its checkpoint, then "
                  f"{t['status']} (seed {t['seed']}, {t['params']}): {t['run_dir']}",
                  file=sys.stderr)
    if summary["best"] is not None:
        print("best configuration, a block for configs/:\n")
        print(yaml.safe_dump(summary["best"], sort_keys=False))
    print(f"results in {out}/ (results.md, results.csv, trials.csv, best.yaml, trials.png)")
