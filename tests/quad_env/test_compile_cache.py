"""The compile cache next to the sources is dropped when any source changed: numba's own check
looks only at the file of a kernel, not at the helpers it inlines from other files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from quad_env import compilation

ROOT = Path(__file__).resolve().parents[2]


def _fake_package(tmp_path: Path, monkeypatch) -> tuple[Path, list[Path]]:
    pkg = tmp_path / "pkg"
    for sub in ("", "envs"):
        (pkg / sub / "__pycache__").mkdir(parents=True, exist_ok=True)
        (pkg / sub / "mod.py").write_text("X = 1\n")
    monkeypatch.setattr(compilation, "PACKAGE", pkg)
    entries = [pkg / "envs" / "__pycache__" / "mod.kernel-1.py311.nbi",
               pkg / "envs" / "__pycache__" / "mod.kernel-1.py311.1.nbc"]
    return pkg, entries


def test_entries_survive_unchanged_sources_and_go_when_any_source_changes(tmp_path,
                                                                          monkeypatch):
    pkg, entries = _fake_package(tmp_path, monkeypatch)
    folders = [pkg, pkg / "envs"]
    compilation._drop_stale(folders)  # first run: no digest yet, nothing to keep
    for e in entries:
        e.write_bytes(b"compiled")
    other = pkg / "envs" / "__pycache__" / "mod.cpython-311.pyc"
    other.write_bytes(b"bytecode")
    compilation._drop_stale(folders)
    assert all(e.exists() for e in entries)  # the same sources: kept
    (pkg / "mod.py").write_text("X = 2\n")  # a helper in another file than the kernel's
    compilation._drop_stale(folders)
    assert not any(e.exists() for e in entries) and other.exists()
    marker = pkg / "__pycache__" / compilation.SOURCES_DIGEST_FILE
    assert marker.read_text() == compilation.sources_digest()


def test_the_package_digest_is_written_on_import_and_matches_its_sources():
    code = ("import quad_env, pathlib; from quad_env import compilation as c; "
            "print((c.PACKAGE / '__pycache__' / c.SOURCES_DIGEST_FILE).read_text() "
            "== c.sources_digest())")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env=env)
    assert out.stdout.strip() == "True", out.stderr
