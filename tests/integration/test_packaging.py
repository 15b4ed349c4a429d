"""The package as a user installs it: a wheel and an sdist built with the standard front-end
(no warnings from the backend, metadata that `twine check` passes), the wheel installed with the
core only into a fresh venv on the oldest and the newest Python admitted, where every id makes,
steps, resets and renders, without torch or any other extra; its compile cache written into
site-packages, then loaded from it read-only with the same bits as the fresh compile. Scripts whose extra is missing name it."""

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMOKE = Path(__file__).with_name("core_smoke.py")
PYENV = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
pytestmark = [pytest.mark.install, pytest.mark.slow]
CORE = {"gymnasium", "numpy", "numba", "pillow"}


def other_python(version: str) -> Path | None:
    """A CPython `version` (e.g. "3.10") under pyenv or on PATH."""
    for candidate in sorted(PYENV.glob(f"{version}.*"), reverse=True):
        if (candidate / "bin" / "python").is_file():
            return candidate / "bin" / "python"
    found = shutil.which(f"python{version}")
    return Path(found) if found else None


def admitted() -> tuple[str, str]:
    """The oldest and newest minor versions the classifiers claim."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    versions = sorted((c.split(" :: ")[-1] for c in meta["classifiers"]
                       if c.startswith("Programming Language :: Python :: 3.")),
                      key=lambda v: tuple(map(int, v.split("."))))
    assert meta["requires-python"] == f">={versions[0]}"
    return versions[0], versions[-1]


@pytest.fixture(scope="session")
def dist(tmp_path_factory):
    """The wheel and sdist, built once for all pytest-xdist workers (a lock on the shared
    temporary folder, as pytest-xdist documents)."""
    from filelock import FileLock

    root = tmp_path_factory.getbasetemp().parent
    out, log = root / "dist", root / "dist.log"
    with FileLock(str(root / "dist.lock")):
        if not log.is_file():
            env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
            r = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
                               capture_output=True, text=True, env=env, timeout=600)
            assert r.returncode == 0, r.stderr[-3000:]
            log.write_text(r.stdout + r.stderr)
    return out, log.read_text()


def test_the_wheel_and_the_sdist_build_without_warnings_and_pass_twine_check(dist):
    out, log = dist
    assert [line for line in log.splitlines() if "warn" in line.lower()] == []
    wheel, sdist = next(out.glob("*.whl")), next(out.glob("*.tar.gz"))
    r = subprocess.run([sys.executable, "-m", "twine", "check", "--strict", str(wheel),
                        str(sdist)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    import zipfile

    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA")))
    lines = meta.decode().splitlines()
    requires = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("Requires-Dist:")]
    core = {r.split(">")[0].split("=")[0].split("<")[0].strip().lower() for r in requires
            if "extra ==" not in r}
    assert core == CORE
    extras = {ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("Provides-Extra:")}
    assert {"train", "rerun", "video", "plots", "sweep", "all"} <= extras
    assert "License-Expression: MIT" in lines


@pytest.mark.long
@pytest.mark.parametrize("which", ["oldest", "newest"])
def test_the_core_wheel_runs_every_id_on_the_oldest_and_newest_python(dist, tmp_path, which):
    version = admitted()[0 if which == "oldest" else 1]
    python = other_python(version)
    if python is None:
        pytest.skip(f"no CPython {version} on this machine")
    out, _ = dist
    venv = tmp_path / "venv"
    subprocess.run([str(python), "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-compile",
                          str(next(out.glob("*.whl")))],
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr[-3000:]
    freeze = subprocess.run([str(py), "-m", "pip", "freeze"], capture_output=True, text=True,
                            check=True).stdout.lower()
    assert "torch" not in freeze and "stable-baselines3" not in freeze and "rerun" not in freeze

    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    first = subprocess.run([str(py), str(SMOKE)], capture_output=True, text=True, env=env,
                           cwd=tmp_path, timeout=600)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "site-packages" in first.stdout and "compiling" in first.stderr
    assert "missing extras named: ['rerun', 'stable_baselines3']" in first.stdout
    pkg = Path(first.stdout.split("quad_env from ")[1].split()[0]).parent
    assert any(pkg.rglob("*.nbi")), "the compile cache went into site-packages"

    # again from the cache it wrote: the same bits as the fresh compile; site-packages made
    # read-only for real where this user may bind-mount it so
    ro = os.geteuid() == 0 and shutil.which("mount") is not None and subprocess.run(
        ["mount", "--bind", "-o", "ro", str(pkg), str(pkg)], capture_output=True).returncode == 0
    try:
        again = subprocess.run([str(py), str(SMOKE)], capture_output=True, text=True, env=env,
                               cwd=tmp_path, timeout=600)
    finally:
        if ro:
            subprocess.run(["umount", str(pkg)], capture_output=True)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "compiling" not in again.stderr  # loaded from the cache in site-packages
    assert again.stdout.split()[-1] == first.stdout.split()[-1]  # fresh or cached: same bits


@pytest.mark.parametrize("script, extra, module", [
    ("train.py", "train", "stable_baselines3"), ("sweep.py", "sweep", "ray"),
    ("evaluate.py", "train", "yaml")])
def test_a_script_whose_extra_is_missing_names_it(script, extra, module):
    code = (f"import sys, runpy; sys.modules[{module!r}] = None; sys.argv = [{script!r}, '-h'];"
            f"runpy.run_path({str(ROOT / script)!r}, run_name='__main__')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f'needs {module}' in r.stderr and f'pip install "quad_env[{extra}]"' in r.stderr
    assert "Traceback" not in r.stderr
