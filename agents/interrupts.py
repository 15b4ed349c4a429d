"""SIGTERM and SIGHUP handled as Ctrl-C: schedulers (Slurm, Ray, Kubernetes, systemd,
`timeout`) stop a process with SIGTERM, a closing terminal sends SIGHUP, and Python's default
for both ends the process at once, with no `finally` and nothing saved.

`handle_signals()` makes them raise `Terminated`, a KeyboardInterrupt, so every Ctrl-C path
(save, mark the run, print the resume command, keep finished results) runs for them too; a
script then exits with `exit_code(exc)`: 128 + the signal's number (143 for SIGTERM, 129 for
SIGHUP; Ctrl-C: 130), as a shell reports a process ended by it. Further signals while the first
is being handled are ignored, so that a scheduler's repeated SIGTERM does not interrupt the save.
SIGINT itself raises KeyboardInterrupt even where the process started with it ignored (a shell
script's `cmd &` does that): Python then installs no handler of its own.
"""

from __future__ import annotations

import signal
import threading


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal other than SIGINT."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"{signal.Signals(signum).name}")


_SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
                 if s is not None)
_stopping = False


def _raise(signum, frame):
    global _stopping
    if _stopping:
        return
    _stopping = True
    raise Terminated(signum)


def handle_signals() -> None:
    """SIGTERM and SIGHUP raise `Terminated`, SIGINT KeyboardInterrupt, in the main thread
    (no-op in other threads)."""
    global _stopping
    if threading.current_thread() is not threading.main_thread():
        return
    _stopping = False
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for s in _SIGNALS:
        signal.signal(s, _raise)


def exit_code(exc: BaseException) -> int:
    """The exit status for an interrupt: 128 + its signal (Ctrl-C: SIGINT, 130)."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else signal.SIGINT)


def describe(exc: BaseException) -> str:
    """"SIGTERM", "SIGHUP" or "KeyboardInterrupt (Ctrl-C)"."""
    return str(exc) if isinstance(exc, Terminated) else "KeyboardInterrupt (Ctrl-C)"


def forward_to_sigint() -> None:
    """SIGTERM and SIGHUP delivered as SIGINT, for a driver whose library stops gracefully on
    Ctrl-C (Ray Tune saves the experiment, and `--resume` continues it)."""
    import os

    if threading.current_thread() is not threading.main_thread():
        return
    for s in _SIGNALS:
        signal.signal(s, lambda signum, frame: os.kill(os.getpid(), signal.SIGINT))
