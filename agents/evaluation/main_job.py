"""The main job behind `evaluate.py`: groups of seeded episodes (agent x task x profile), their
results written as each group finishes, recordings, plots, and the comparison table."""

from __future__ import annotations

import os
import platform
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym

from agents import interrupts, runs
from agents.learned import AgentLoadError
from agents.loading import LEARNED, NAMES, SHIPPED, load_agent
from agents.training.provenance import git_commit
from quad_env.envs.recording import write_rrd
from quad_env.files import describe_free, free_space

from .episodes import episodes_needed, run_episodes
from .plots import plot_task
from .results import episode_row, markdown_table, summarize, write_results

BASELINES = ("feedforward", "feedback")


def default_agents(env_id: str) -> tuple[str, ...]:
    """Every shipped policy for `env_id` (PPO and SAC everywhere, TD3 on Hover), then the
    analytic baselines."""
    return (*(a for a in LEARNED if env_id in SHIPPED[a]), *BASELINES)
RRD_BYTES_PER_STEP = 600  # a recording per episode step: 600 bytes on average in the main job
RECORD = {"none": (), "first": (0,), "all": True}  # --record -> the episodes logged per group


@dataclass
class Group:
    """The episodes of one agent on one task and profile, run side by side."""

    env_id: str
    name: str
    agent: object
    profile: str
    episodes: int


#: episodes per random profile when none are asked for: the Maneuver's landing rates lie close
#: together (62 to 68 % over 100 episodes), and 10 episodes give a 95 % interval of +/- 25 %
DEFAULT_EPISODES = {"quad_env/Maneuver-v1": 50}
DEFAULT_EPISODES_OTHERS = 10


def episodes_for(profile: str, asked: int | None, env_id: str) -> int:
    """The episodes asked for (or the env's default), one for a profile without randomness."""
    return episodes_needed(profile, asked if asked is not None
                           else DEFAULT_EPISODES.get(env_id, DEFAULT_EPISODES_OTHERS))


def check_out(out: Path) -> None:
    """Create `out` and check that it is writable (OSError otherwise)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / ".write_test").touch()
    (out / ".write_test").unlink()


def make_groups(agents, env_ids, profiles, episodes: int | None, vehicle: str
                ) -> tuple[list[Group], list[str]]:
    """The groups to run and the default agents skipped (a shipped policy that is missing);
    an agent asked for by name that cannot be loaded raises AgentLoadError or ValueError."""
    groups, skipped = [], []
    for env_id in env_ids:
        for spec in agents or default_agents(env_id):
            try:
                agent = load_agent(spec, env_id, vehicle)
            except (AgentLoadError, ValueError) as exc:
                if agents:
                    raise
                skipped.append(f"{spec} on {env_id}: {exc}")
                continue
            name = Path(spec).name if spec not in NAMES else spec
            groups += [Group(env_id, name, agent, prof, episodes_for(prof, episodes, env_id))
                       for prof in profiles]
    return groups, skipped


def _env_core(env_id: str, vehicle: str):
    """The env's simulation core (task reference, vehicle params) for recordings and plots."""
    return gym.make(env_id, vehicle=vehicle).unwrapped.core


class MainJob:
    """Runs the groups into `out`: results.json/csv and summary.md rewritten after each group
    (atomically), .rrd recordings, then plots and the table. Ctrl-C keeps what finished."""

    def __init__(self, groups: list[Group], out: Path, *, seed: int,
                 vehicle: str, record: str, plots: bool, progress: bool, argv: list[str],
                 skipped=()):
        self.groups, self.out, self.seed, self.vehicle = groups, out, seed, vehicle
        self.record, self.plots, self.progress = record, plots, progress
        self.skipped = list(skipped)
        env_ids = sorted({g.env_id for g in groups})
        self.cores = {env_id: _env_core(env_id, vehicle) for env_id in env_ids}
        limits = {env_id: gym.spec(env_id).max_episode_steps for env_id in env_ids}
        self.total_steps = sum(g.episodes * limits[g.env_id] for g in groups)
        self.meta = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                     "machine": f"{platform.machine()}, {platform.system()}, {os.cpu_count()} "
                                f"CPUs, Python {platform.python_version()}",
                     "command": shlex.join(["python", "evaluate.py", *argv]),
                     "git_commit": git_commit(), "seed": seed, "vehicle": vehicle,
                     "episodes": {f"{g.env_id} {g.profile}": g.episodes for g in groups},
                     "skipped": self.skipped}
        self.rows: list[dict] = []
        self.logs_by_task: dict[tuple, dict] = {}

    def warn_size(self) -> None:
        """Say how large `--record all` may get, and warn where the disk has less free."""
        if self.record != "all":
            return
        size = self.total_steps * RRD_BYTES_PER_STEP
        free = free_space(self.out)
        if sum(g.episodes for g in self.groups) > 20 or (free is not None and size > free):
            short = (f"; only {describe_free(self.out)}: the recordings may not fit"
                     if free is not None and size > free else "")
            print(f"--record all: up to {size / 1e6:,.0f} MB of .rrd files in "
                  f"{self.out / 'recordings'}{short}", file=sys.stderr)

    def _run_group(self, g: Group, bar) -> None:
        want = RECORD[self.record] or ((0,) if self.plots else ())
        res = run_episodes(g.agent, g.env_id, g.episodes, profile=g.profile, seed=self.seed,
                           vehicle=self.vehicle, log=want,
                           progress=bar.update if bar is not None else None)
        self.rows += [episode_row(g.name, g.env_id, g.profile, self.vehicle, ep)
                      for ep in res.episodes]
        if 0 in res.logs:
            self.logs_by_task.setdefault((g.env_id, g.profile), {})[g.name] = res.logs[0].arrays()
        if self.record != "none":
            core = self.cores[g.env_id]
            for i, lg in res.logs.items():
                write_rrd(lg.arrays(), self.out / "recordings" / g.env_id.split("/")[-1] /
                          f"{g.name}_{g.profile}_seed{self.seed + i}.rrd", params=core.params,
                          reference=core.task.reference, task_name=core.task.name)

    def _write(self, status: str, t0: float) -> list[dict]:
        self.meta["wall_clock_s"] = round(time.time() - t0, 1)
        summary = summarize(self.rows)
        write_results(self.out, self.rows, summary, self.meta | {"status": status})
        return summary

    def _plot(self) -> None:
        for (env_id, prof), logs in self.logs_by_task.items():
            core = self.cores[env_id]
            plot_task(self.out / "plots" / f"{env_id.split('/')[-1]}_{prof}.png", env_id, prof,
                      logs, core.task.reference, core.task.name, core.params)

    def run(self) -> int:
        """Every group, then plots and the table; 0, or 128 + the signal when interrupted
        (Ctrl-C: 130, SIGTERM: 143), 1 when a write failed (what finished stays written); the
        output folder is held by this process (`agents.runs.owned`) until it returns."""
        with runs.owned(self.out, "evaluation output"):
            return self._run()

    def _run(self) -> int:
        self.warn_size()
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=self.total_steps, unit=" episode-steps", unit_scale=True,
                       dynamic_ncols=True, disable=None)  # (None: off when not a terminal)
        status, done, t0, code = "done", 0, time.time(), 0
        try:
            for g in self.groups:
                if bar is not None:
                    bar.set_description(f"{g.name} {g.env_id.split('/')[-1]} {g.profile}")
                self._run_group(g, bar)
                done += 1
                self._write("running", t0)
        except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP (agents.interrupts)
            status, code = "interrupted", interrupts.exit_code(exc)
        except OSError as exc:  # a full disk: the groups before stay written
            status, code = "failed", 1
            print(f"error: {exc}", file=sys.stderr)
        if bar is not None:
            bar.close()
        try:
            summary = self._write(status, t0)
        except OSError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        if self.plots and status != "failed":
            self._plot()
        print(markdown_table(summary))
        for s in self.skipped:
            print(f"skipped: {s}")
        print(f"{len(self.rows)} episodes in {self.meta['wall_clock_s']} s; results in "
              f"{self.out}/ (results.json, results.csv, summary.md, plots/, recordings/)")
        if status != "done":
            print(f"{status}: {done} of {len(self.groups)} groups finished; their results "
                  f"are in {self.out}/", file=sys.stderr)
        return code
