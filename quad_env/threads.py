"""How many threads the batched kernels use, and the small pool that runs them.

The env step and the dynamics run large batches in blocks of vehicles on several threads: the
caller and `threads - 1` workers each enter a compiled loop once per step and take blocks from
a shared atomic counter until none is left, so a thread that the operating system has paused
(another process on its core) holds up at most the block it took, and the others take the
rest. (numba's `prange` splits the batch into one equal share per thread up front: with one
core taken by another process, every step waited for the paused thread, 14x to 40x slower;
`docs/speed.md`.) The compiled loops release the GIL and claim blocks without it.

Default thread count (`default_threads`): the environment variable `QUAD_ENV_THREADS` if set,
else the CPUs this process may use: its CPU affinity, capped by a cgroup CPU quota (containers,
CI runners) and by the CPUs Ray assigned to the task or actor it runs in. Training keeps torch
on one thread (small MLPs): the learner and the env step take turns, never run together.
"""

from __future__ import annotations

import math
import os
import sys
import threading
from collections.abc import Callable

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from . import arguments
from .compilation import inline

ENV_VAR = "QUAD_ENV_THREADS"


def available_cpus() -> int:
    """CPUs this process may run on: its affinity mask, capped by a cgroup v2/v1 CPU quota and,
    inside a Ray task or actor, by the CPUs Ray assigned to it."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    for cap in (_cgroup_quota(), _ray_cpus()):
        if cap is not None:
            n = min(n, max(1, math.ceil(cap)))
    return max(1, n)


def _ray_cpus() -> float | None:
    """The CPUs Ray assigned to this worker (None outside a Ray task or actor)."""
    ray = sys.modules.get("ray")
    if ray is None:
        return None
    try:
        if not ray.is_initialized():
            return None
        ctx = ray.get_runtime_context()
        if ctx.worker.mode != ray.WORKER_MODE:  # the driver: no share of its own
            return None
        return ctx.get_assigned_resources().get("CPU")
    except Exception:  # noqa: BLE001  (any Ray version without these: no cap)
        return None


def _cgroup_quota() -> float | None:
    """The cgroup's CPU quota in CPUs (None: none set or not readable)."""
    try:
        with open("/sys/fs/cgroup/cpu.max") as f:  # cgroup v2: "max 100000" or "200000 100000"
            quota, period = f.read().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        pass
    try:  # cgroup v1
        with open("/sys/fs/cgroup/cpu/cpu.cfs_quota_us") as f:
            quota = int(f.read())
        with open("/sys/fs/cgroup/cpu/cpu.cfs_period_us") as f:
            period = int(f.read())
        return None if quota <= 0 else quota / period
    except (OSError, ValueError):
        return None


def check_threads(threads, name: str = "num_threads") -> int:
    """A thread count as an int >= 1; TypeError or ValueError naming `name` otherwise."""
    return arguments.number(name, threads, low=1, integer=True)


def default_threads() -> int:
    """`QUAD_ENV_THREADS` if set, else `available_cpus()`."""
    value = os.environ.get(ENV_VAR, "").strip()
    if value:
        if not value.isdigit():
            raise ValueError(f"{ENV_VAR} must be a positive integer, got {value!r}")
        return check_threads(int(value), ENV_VAR)
    return available_cpus()


def resolve_threads(threads: int | None) -> int:
    """`threads` checked, or the default when None."""
    return default_threads() if threads is None else check_threads(threads)


@intrinsic
def atomic_add(typingctx, arr, idx, val):
    """counter[idx] += val as one atomic operation in compiled code; returns the old value."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        i = context.cast(builder, args[1], signature.args[1], types.intp)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [i])
        v = context.cast(builder, args[2], signature.args[2], types.int64)
        return builder.atomic_rmw("add", ptr, v, "seq_cst")

    return types.int64(arr, idx, val), codegen


# The compiled side of a job: a loop that claims a range of blocks (`claim`), runs it, counts
# it done with atomic_add(counter, DONE, blocks in it), until none is left; it returns how many
# blocks were done after its last range (the thread that finishes the last one sees the total).
CLAIMED, DONE = 0, 1


@inline
def claim(counter, blocks, threads):
    """The next range [b0, b1) of `blocks` for this thread (b0 >= blocks: none left): half of
    a thread's share of what is left, at least one block (guided scheduling: large contiguous
    ranges first, for locality; small ones at the end, so a paused thread holds up little)."""
    left = blocks - counter[CLAIMED]  # a guess: other threads may claim in between
    size = max(1, left // (2 * threads))
    b0 = atomic_add(counter, CLAIMED, size)
    return b0, min(b0 + size, blocks)


class _Job:
    """One call of `run_claimed`: its counters, and an event for the last block done."""

    def __init__(self, call: Callable[[np.ndarray], int], blocks: int):
        self.call, self.blocks = call, blocks
        self.counter = np.zeros(2, np.int64)  # its own: a late worker finds it used up
        self.all_done = threading.Event()
        self.error: BaseException | None = None

    def work(self) -> None:
        try:
            if self.call(self.counter) >= self.blocks:
                self.all_done.set()
        except BaseException as exc:  # noqa: BLE001  (re-raised by `wait`)
            self.error = exc
            self.all_done.set()

    def wait(self) -> None:
        if self.counter[DONE] < self.blocks and self.error is None:
            self.all_done.wait()
        if self.error is not None:
            raise self.error


class _Pool:
    """Worker threads that join the current job when woken (daemons, started on demand)."""

    def __init__(self):
        self.lock = threading.Lock()  # one job at a time; others run on their own thread
        self.wake = threading.Semaphore(0)
        self.job: _Job | None = None
        self.workers: list[threading.Thread] = []

    def _loop(self) -> None:
        while True:
            self.wake.acquire()
            job = self.job  # maybe a later job than the one that woke it: it helps there
            if job is not None:
                job.work()

    def run(self, call: Callable[[np.ndarray], int], blocks: int, threads: int) -> None:
        job = _Job(call, blocks)
        if not self.lock.acquire(blocking=False):  # another thread's job is running
            job.work()
            job.wait()
            return
        try:
            helpers = min(threads, blocks) - 1
            while len(self.workers) < helpers:
                t = threading.Thread(target=self._loop, name="quad_env-worker", daemon=True)
                t.start()
                self.workers.append(t)
            self.job = job
            for _ in range(helpers):
                self.wake.release()
            job.work()
            job.wait()
        finally:
            self.job = None
            self.lock.release()


_pool = _Pool()


def _after_fork_in_child() -> None:  # threads do not survive fork: start afresh
    global _pool
    _pool = _Pool()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def run_claimed(call: Callable[[np.ndarray], int], blocks: int, threads: int) -> None:
    """Run `call(counter)` on up to `threads` threads (the caller's included) until its
    `blocks` blocks are done, re-raising an error. `call` is a compiled loop that claims blocks
    from the counter (see CLAIMED, DONE) and releases the GIL (numba, nogil=True)."""
    _pool.run(call, blocks, max(1, threads))
