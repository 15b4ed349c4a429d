"""The commit a run records: code changes make it "-dirty"; the data that training writes into
the checkout (shipped policies, the benchmark's copies of run files) do not."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _commit_in(clone: Path) -> str:
    code = "from agents.training.provenance import git_commit; print(git_commit())"
    return subprocess.run([sys.executable, "-c", code], cwd=clone, capture_output=True,
                          text=True, check=True, timeout=60,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(clone)}).stdout.strip()


def test_a_run_records_a_clean_commit_beside_written_data_and_a_dirty_one_beside_edited_code(
        tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(clone)], check=True,
                   timeout=120)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=clone, capture_output=True,
                          text=True, check=True).stdout.strip()
    assert _commit_in(clone) == head
    for data in sorted((clone / "docs" / "training_runs").glob("*/evaluations.csv"))[:1] + \
            sorted((clone / "policies").glob("*/*/evaluations.csv"))[:1]:
        data.write_text(data.read_text() + "1,2,3\n")
    assert _commit_in(clone) == head
    (clone / "agents" / "runs.py").write_text((clone / "agents" / "runs.py").read_text() + "\n")
    assert _commit_in(clone) == head + "-dirty"
