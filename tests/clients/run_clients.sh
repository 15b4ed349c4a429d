#!/usr/bin/env bash
# The clients the project should not depend on, installed against requirements.lock in a venv of
# their own and used as their docs say: rl_zoo3 train / enjoy (rendering on) / record_video by id,
# and torchrl's GymWrapper with check_env_specs on the native vector env.
# Usage: bash tests/clients/run_clients.sh [VENV]   (default: .venv-clients; about 3 minutes)
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${1:-.venv-clients}
export OMP_NUM_THREADS=1
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q -c requirements.lock -e ".[dev]" rl_zoo3==2.9.2 torchrl==0.15.0 \
    tensordict==0.15.7
py="$venv/bin/python"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== torchrl"
"$py" tests/clients/check_torchrl.py 2>&1 | grep -v "\[torchrl\]\[INFO\]"

echo "== rl_zoo3 train"
"$py" -m rl_zoo3.train --algo ppo --env quad_env/Hover-v1 --gym-packages quad_env \
    -conf tests/clients/zoo_ppo.yml -f "$work/logs" --seed 0 --eval-freq -1 > "$work/train.log"
ls "$work/logs/ppo/quad_env-Hover-v1_1/quad_env-Hover-v1.zip"

echo "== rl_zoo3 enjoy (rendering on)"
"$py" -m rl_zoo3.enjoy --algo ppo --env quad_env/Hover-v1 --gym-packages quad_env \
    -f "$work/logs" -n 300 2>&1 | grep -E "Episodes|Mean reward|render_mode"

echo "== rl_zoo3 record_video (no --gym-packages: the ids come from importing quad_env)"
"$py" - "$work" <<'PY'
import runpy, sys
import quad_env  # noqa: F401
work = sys.argv[1]
sys.argv = ["record_video", "--algo", "ppo", "--env", "quad_env/Hover-v1", "-f", f"{work}/logs",
            "-n", "100", "-o", f"{work}/video"]
runpy.run_module("rl_zoo3.record_video", run_name="__main__")
PY
"$py" - "$work" <<'PY'
import glob, sys
import imageio_ffmpeg
(path,) = glob.glob(f"{sys.argv[1]}/video/*.mp4")
frames, secs = imageio_ffmpeg.count_frames_and_secs(path)
assert frames >= 100, frames
print(f"record_video: {frames} frames, {secs:.2f} s of mp4")
PY
echo "all clients passed"
