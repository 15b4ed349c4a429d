"""The run folder: what `train.py` writes, `--resume` and `LearnedAgent.load` read, in one place.

A run folder is self-describing:

    config.yaml        algo, env id, seed, the resolved config block and the env it trained
                       on (`agents.training.provenance.env_record`: defaults, spaces, a probe)
    meta.json          command lines, git commit, versions, seeds, steps, wall-clock, steps/s,
                       status; "pretrain": a warm start's statistics and its own wall-clock
                       (not in wall_clock_s, which is the RL training's)
    model.zip          latest model (checkpoints, Ctrl-C, the end); vecnormalize.pkl beside it
    replay_buffer.pkl  off-policy algorithms, with --save-replay-buffer
    actor_average.npz  the moving average of the actor's weights (config `actor_average`)
    best/              model and stats of the best evaluation (the shipped policy); score.txt
    evaluations.csv    evaluation history (success rate, RMSE, return per profile)
    tb/                TensorBoard logs
    .lock              held by the process that writes the folder (`owned`)

Every file is written whole or not at all (a temporary file renamed over it), so a kill at any
instant leaves a folder that loads or resumes, or is refused with a clear message.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import time
import zipfile
from pathlib import Path

import yaml

from quad_env.files import replace_all_via, write_atomic

MODEL, NORM, CONFIG, META = "model.zip", "vecnormalize.pkl", "config.yaml", "meta.json"
REPLAY_BUFFER, EVALUATIONS, BEST, SCORE = ("replay_buffer.pkl", "evaluations.csv", "best",
                                           "score.txt")
AVERAGE = "actor_average.npz"
TENSORBOARD = "tb"
LOCK = ".lock"


class RunFolderError(ValueError):
    """A run folder (or a file in it) that is missing, corrupt or not a run's."""


class FolderBusy(RunFolderError):
    """A folder another process is writing (its lock is held)."""


@contextlib.contextmanager
def owned(folder: Path, what: str = "run folder"):
    """Hold `folder`'s advisory lock (`fcntl.flock` on folder/.lock) while the block runs:
    FolderBusy, naming the process that holds it, when another one does. The kernel drops a
    lock with its process, so one left by a killed process (SIGKILL, power loss) blocks
    nothing. Creates the folder."""
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    f = open(folder / LOCK, "a+")  # noqa: SIM115  (held for the block)
    try:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise FolderBusy(f"{folder} is in use: the {what} is being written by process "
                             f"{holder}; wait for it, stop it, or use another folder") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        yield folder
    finally:
        f.close()  # (releases the lock)


def check_free(folder: Path, what: str = "run folder") -> None:
    """FolderBusy now if another process holds `folder` (a quick check before the slow work
    of getting ready; `owned` is what holds it)."""
    if (Path(folder) / LOCK).is_file():
        with owned(folder, what):
            pass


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
    """Model, normalisation stats (and the replay buffer when asked) into `folder`, each through
    a temporary file renamed over the old one (an interrupt never leaves half a model); a
    write that fails raises `quad_env.files.WriteError` naming the file and the free space."""
    folder.mkdir(parents=True, exist_ok=True)
    items = [(folder / MODEL, model.save)]
    venv = model.get_vec_normalize_env()
    if venv is not None:
        items.append((folder / NORM, venv.save))
    if replay_buffer and hasattr(model, "save_replay_buffer"):
        items.append((folder / REPLAY_BUFFER, model.save_replay_buffer))
    # the model renamed last: a kill between the renames never leaves it without its stats;
    # "tmp_model.zip", not "model.zip.tmp": SB3 appends ".zip" to a name without it
    replace_all_via([(p, save, p.with_name("tmp_" + p.name)) for p, save in items])


def read_best_score(run_dir: Path) -> tuple[float, float] | None:
    """(success, return) of the best evaluation so far, or None before the first."""
    path = run_dir / BEST / SCORE
    if not path.is_file():
        return None
    a, b, *kind = path.read_text().split()
    # a file of the former RMSE tie-break: its success rate stands, any return beats it
    return float(a), float(b) if kind == ["return"] else float("-inf")


def write_best_score(run_dir: Path, score: tuple[float, float]) -> None:
    write_atomic(run_dir / BEST / SCORE, f"{score[0]} {score[1]} return")


def append_evaluation(run_dir: Path, row: dict) -> None:
    """One row more in evaluations.csv, the header first in a new file (the file rewritten
    whole: a kill never leaves half a row)."""
    path = run_dir / EVALUATIONS
    buf = io.StringIO()
    if path.is_file():
        buf.write(path.read_text())
    w = csv.DictWriter(buf, fieldnames=list(row), lineterminator="\r\n")
    if buf.tell() == 0:
        w.writeheader()
    w.writerow(row)
    write_atomic(path, buf.getvalue())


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
