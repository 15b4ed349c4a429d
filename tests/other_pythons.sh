#!/usr/bin/env bash
# The core's tests (tests/quad_env) on other Pythons, each in a fresh venv with the core install
# only (no extras: the tests that need one are skipped, naming it). Not part of the suite: a
# cold compile per Python takes minutes here; the suite itself installs the wheel on the oldest
# and newest Python (tests/integration/test_packaging.py).
#
#     bash tests/other_pythons.sh [3.10 3.13 ...]     (default: 3.10 3.13, found under pyenv)
set -euo pipefail
cd "$(dirname "$0")/.."
versions=("${@:-3.10 3.13}")
read -r -a versions <<< "${versions[*]}"
root="${PYENV_ROOT:-$HOME/.pyenv}/versions"
for v in "${versions[@]}"; do
    py=$(ls -d "$root/$v".*/bin/python 2>/dev/null | sort -V | tail -1 || true)
    py=${py:-$(command -v "python$v" || true)}
    if [ -z "$py" ]; then echo "python $v: not found, skipped"; continue; fi
    venv=$(mktemp -d)/venv
    "$py" -m venv "$venv"
    "$venv/bin/pip" install -q . pytest pytest-xdist hypothesis
    echo "== $("$venv/bin/python" --version), numpy $("$venv/bin/python" -c 'import numpy; print(numpy.__version__)')"
    "$venv/bin/python" -m pytest -q -p no:cacheprovider -n 2 -m "not compile" tests/quad_env
done
