"""The README's Python snippets run as written (a block that needs a client the project does not
depend on, torchrl, is skipped where it is not installed)."""

import importlib.util
import re
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_the_readme_has_its_snippets():
    assert len(BLOCKS) >= 2 and any("make_vec_env" in b for b in BLOCKS)


@pytest.mark.long
@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_readme_snippet_runs(k, tmp_path, monkeypatch):
    import torch

    torch.set_num_threads(1)
    monkeypatch.chdir(tmp_path)  # (videos and logs land here)
    code = BLOCKS[k]
    if "torchrl" in code and importlib.util.find_spec("torchrl") is None:
        code = "\n".join(line for line in code.splitlines()
                         if "torchrl" not in line and "GymWrapper" not in line)
    namespace: dict = {}
    if k > 0:  # later blocks build on the quick start's imports
        exec(BLOCKS[0], namespace)  # noqa: S102
    exec(code, namespace)  # noqa: S102
