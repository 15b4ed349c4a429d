"""`in_process(script, *args)`: a script's `main(argv)` run in this process, with what it prints
captured and the signal handlers it installs put back after: what `subprocess.run` of the script
returns, without its 3 to 5 s of imports (torch, SB3) per call. Tests of signals, locks and kills
run the scripts as real subprocesses instead."""

import contextlib
import importlib
import io
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_SIGNALS = [s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s]


def in_process(script: str, *args: str, progress_flag: bool = True
               ) -> subprocess.CompletedProcess:
    """(`progress_flag`: pass `--no-progress`, which train.py and evaluate.py take.)"""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    main = importlib.import_module(Path(script).stem).main
    argv = ["--no-progress", *args] if progress_flag else list(args)
    handlers = {s: signal.getsignal(s) for s in _SIGNALS}
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's errors
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
    return subprocess.CompletedProcess([script, *argv], code, out.getvalue(), err.getvalue())
