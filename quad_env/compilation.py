"""How the compiled kernels are built (one set of numba flags), where numba keeps them, and the
one line said while they compile.

Every compiled function of the package uses one of the decorators below. All are strict IEEE
arithmetic (no fast-math): every compiled copy of the same code (a serial or parallel step, a
fresh compile or the cache) rounds alike, so a vehicle's trajectory does not depend on the path
that ran it. Kernels over arrays the Python caller owns run without numba's reference counting
(NRT): nothing in them allocates, and it cost the env step a third of its time.

numba caches compiled code next to the sources (`__pycache__`) when that is writable, else in
the user-wide cache (`~/.cache/numba`); numba holds an entry valid while the file of the
function's own source keeps its time stamp and size, and on the same CPU. A kernel inlines
helpers from other files (the reward, the tracking errors), so `configure_cache()`, which runs
on `import quad_env` before any kernel is defined, also drops the package's cache when any of
its sources changed (a digest of them all, `SOURCES_DIGEST_FILE`), and:

- an installed package whose folder is read-only keeps working from the cache shipped in it:
  its entries are copied into the user-wide cache, where numba looks next;
- with neither writable (a read-only install and home), numba would refuse to define the
  kernels ("no locator available"): the cache goes to a temporary folder instead, with a notice.

`announce(what, dispatcher)` prints one line on stderr before the first compilation of a
process when the cache holds nothing for `dispatcher` (a fresh install, a new CPU).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numba
from numba import njit
from numba.core.caching import _CacheLocator

from .files import replace_via, writable_folder

_STRICT = dict(cache=True, error_model="numpy")
jit = njit(**_STRICT)  # functions that allocate (reference counting on)
jit_nogil = njit(nogil=True, **_STRICT)  # ... and release the GIL (run on worker threads)
kernel = njit(nogil=True, _nrt=False, **_STRICT)  # entry points over the caller's arrays
# per-vehicle helpers: compiled once each and inlined by LLVM (numba's own IR-level inlining,
# `inline="always"`, re-types a helper at every call site: most of the compile time)
inline = njit(forceinline=True, _nrt=False, **_STRICT)


def typed_inline(signature: str):
    """`inline` compiled for one signature only (a literal argument would compile one version
    per value)."""
    return njit(signature, forceinline=True, _nrt=False, **_STRICT)


PACKAGE = Path(__file__).resolve().parent
SOURCES_DIGEST_FILE = "numba_sources.sha256"  # in the package's __pycache__
COMPILE_SECONDS = "10 to 30 s"  # a cold start measured 13 to 14 s here (bench_cold_start.py)
_announced: set[str] = set()


def _user_wide_cache() -> Path:
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def _shipped() -> dict[Path, list[Path]]:
    """{source folder: its cache files} for the package's folders that hold numba caches."""
    out = {}
    for cache in PACKAGE.rglob("__pycache__"):
        files = [f for f in cache.iterdir() if f.suffix in (".nbi", ".nbc")]
        if files:
            out[cache.parent] = files
    return out


def _copy_into(root: Path, shipped: dict[Path, list[Path]]) -> None:
    """The shipped cache files into `root`, where numba's user-level locators look for them."""
    for folder, files in shipped.items():
        dest = root / _CacheLocator.get_suitable_cache_subpath(str(folder / "x.py"))
        try:
            dest.mkdir(parents=True, exist_ok=True)
            for f in files:
                if not (dest / f.name).exists():
                    shutil.copy2(f, dest / f.name)
        except OSError:
            return


def sources_digest() -> str:
    """sha256 over the package's Python sources (paths and contents)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _drop_stale(folders: list[Path]) -> None:
    """Delete the cache entries next to the sources when the sources' digest is not the one
    they were compiled from (a kernel's entry would otherwise outlive an edit to a helper it
    inlines from another file)."""
    digest, marker = sources_digest(), PACKAGE / "__pycache__" / SOURCES_DIGEST_FILE
    try:
        if marker.read_text() == digest:
            return
    except OSError:
        pass
    for folder in folders:
        for f in (folder / "__pycache__").glob("*.nb[ic]"):
            f.unlink(missing_ok=True)
    # a temporary file per process: workers importing at once do not share one
    replace_via(marker, lambda tmp: tmp.write_text(digest),
                tmp=marker.with_name(f"{marker.name}.{os.getpid()}.tmp"))


def configure_cache() -> None:
    """Pick a cache numba can write (see the module docstring); quiet when nothing is wrong."""
    if numba.config.CACHE_DIR:  # the user chose (NUMBA_CACHE_DIR)
        return
    folders = sorted({p.parent for p in PACKAGE.rglob("*.py")})
    if all(writable_folder(f / "__pycache__") for f in folders):
        _drop_stale(folders)
        return
    shipped = _shipped()
    user = _user_wide_cache()
    if writable_folder(user):
        _copy_into(user, shipped)
        return
    tmp = Path(tempfile.mkdtemp(prefix="quad_env-numba-"))
    numba.config.CACHE_DIR = str(tmp)
    _copy_into(tmp, shipped)
    print(f"quad_env: neither the package folder nor {user} is writable; compiled kernels are "
          f"cached in {tmp} for this process (set NUMBA_CACHE_DIR to keep them)",
          file=sys.stderr)


def is_cached(dispatcher) -> bool:
    """Whether `dispatcher` has compiled code in this process or a valid entry in the cache
    (True when that cannot be told)."""
    if dispatcher.signatures:
        return True
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001  (numba internals: say nothing rather than fail)
        return True


def announce(what: str, dispatcher) -> None:
    """One line on stderr before `dispatcher` first compiles (once per process and `what`)."""
    if what in _announced:
        return
    _announced.add(what)
    if not is_cached(dispatcher):
        print(f"quad_env: compiling {what} for this machine (once; about {COMPILE_SECONDS}, "
              f"then loaded from numba's cache)", file=sys.stderr, flush=True)
