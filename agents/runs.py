"""The run folder: what `train.py` writes, `--resume` and `LearnedAgent.load` read, in one place.

A run folder is self-describing:

    config.yaml        algo, env id, seed, the resolved config block and the env it trained
                       on (`agents.training.provenance.env_record`: defaults, spaces, a probe)
    meta.json          command lines, git commit, versions, seeds, steps, wall-clock, steps/s,
                       status; "pretrain": a warm start's statistics and its own wall-clock
                       (not in wall_clock_s, which is the RL training's)
    model.zip          latest model (checkpoints, Ctrl-C, the end); vecnormalize.pkl beside it
    replay_buffer.pkl  off-policy algorithms, with --save-replay-buffer
    best/              model and stats of the best evaluation (the shipped policy); score.txt
    evaluations.csv    evaluation history (success rate, RMSE, return per profile)
    tb/                TensorBoard logs
"""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path

import yaml

from .files import write_atomic

MODEL, NORM, CONFIG, META = "model.zip", "vecnormalize.pkl", "config.yaml", "meta.json"
REPLAY_BUFFER, EVALUATIONS, BEST, SCORE = ("replay_buffer.pkl", "evaluations.csv", "best",
                                           "score.txt")
TENSORBOARD = "tb"


class RunFolderError(ValueError):
    """A run folder (or a file in it) that is missing, corrupt or not a run's."""


def default_run_dir(algo: str, env_id: str, seed: int) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{algo}_{env_id.split('/')[-1]}_s{seed}_{stamp}"


def write_meta(run_dir: Path, meta: dict) -> None:
    write_atomic(run_dir / META, json.dumps(meta, indent=2, default=str))


def write_config(run_dir: Path, conf_data: dict) -> None:
    write_atomic(run_dir / CONFIG, yaml.safe_dump(conf_data, sort_keys=False))


def read_config(run_dir: Path) -> dict:
    """config.yaml of a run folder as a dict ({} where there is none)."""
    if not (run_dir / CONFIG).is_file():
        return {}
    return yaml.safe_load((run_dir / CONFIG).read_text()) or {}


def save_run_state(model, folder: Path, replay_buffer: bool = False) -> None:
    """Model, normalisation stats (and the replay buffer when asked) into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / ("tmp_" + MODEL)
    model.save(tmp)
    tmp.replace(folder / MODEL)  # atomic: an interrupt never leaves half a model
    venv = model.get_vec_normalize_env()
    if venv is not None:
        tmp = folder / ("tmp_" + NORM)
        venv.save(tmp)
        tmp.replace(folder / NORM)
    if replay_buffer and hasattr(model, "save_replay_buffer"):
        model.save_replay_buffer(folder / REPLAY_BUFFER)


def read_best_score(run_dir: Path) -> tuple[float, float] | None:
    """(success, return) of the best evaluation so far, or None before the first."""
    path = run_dir / BEST / SCORE
    if not path.is_file():
        return None
    a, b, *kind = path.read_text().split()
    # a file of the former RMSE tie-break: its success rate stands, any return beats it
    return float(a), float(b) if kind == ["return"] else float("-inf")


def write_best_score(run_dir: Path, score: tuple[float, float]) -> None:
    (run_dir / BEST / SCORE).write_text(f"{score[0]} {score[1]} return")


def read_run(run_dir: Path) -> tuple[dict, dict]:
    """The saved run (algo, env_id, seed, block) and meta.json of a run folder to resume;
    FileNotFoundError where it is not a run folder, RunFolderError where a file is corrupt."""
    if not (run_dir / CONFIG).is_file() or not (run_dir / MODEL).is_file():
        raise FileNotFoundError(f"--resume {str(run_dir)!r}: not a run folder with {CONFIG} "
                                f"and {MODEL}")
    try:
        saved = yaml.safe_load((run_dir / CONFIG).read_text())
        algo, env_id, seed, block = (saved["algo"], saved["env_id"], saved["seed"],
                                     saved["config"])
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise RunFolderError(f"--resume: {run_dir / CONFIG} is corrupt or not a run's config "
                             f"({type(exc).__name__}: {exc})") from exc
    try:
        meta = json.loads((run_dir / META).read_text())
        meta["commands"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RunFolderError(f"--resume: {run_dir / META} is missing or corrupt "
                             f"({type(exc).__name__}: {exc})") from exc
    if not zipfile.is_zipfile(run_dir / MODEL):
        raise RunFolderError(f"--resume: {run_dir / MODEL} is not a valid SB3 model (not a zip)")
    if block.get("normalize") and not (run_dir / NORM).is_file():
        raise RunFolderError(f"--resume: the run normalises observations but {run_dir / NORM} "
                             f"is missing; without its statistics the policy would see other "
                             f"inputs than it was trained on")
    return {"algo": algo, "env_id": env_id, "seed": seed, "block": block}, meta


def model_location(path: Path, prefer_best: bool = True) -> tuple[Path, Path]:
    """(model file, run folder) of a run folder, its best/ or a model file inside one."""
    if path.is_dir():
        folder = path / BEST if prefer_best and (path / BEST / MODEL).is_file() else path
        run_dir = path.parent if path.name == BEST and not (path / CONFIG).is_file() else path
        return folder / MODEL, run_dir
    return path, path.parent.parent if path.parent.name == BEST else path.parent
