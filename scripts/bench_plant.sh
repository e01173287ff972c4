#!/usr/bin/env bash
# Multibody-plant step benchmark (issue 7), both sides in one run: the criterion
# bench `plant_step` (poise's MultibodyPlant, G1 standing on 8 contact points,
# dt = 0.5 ms), then benches/plant_peers.py (MuJoCo's mj_step on the same URDF with
# the same 8 contact points as spheres, same dt). Uses its own venv with `mujoco`
# from PyPI.
#
#   ./scripts/bench_plant.sh                        # both, summaries on stdout
#   ./scripts/bench_plant.sh --steps 50000          # arguments go to plant_peers.py
#   POISE_PLANT_VENV=/path ./scripts/bench_plant.sh # another venv (default .venv-plant)
set -euo pipefail
cd "$(dirname "$0")/.."

venv="$(realpath -m "${POISE_PLANT_VENV:-.venv-plant}")"
if [ ! -x "$venv/bin/python" ]; then
  echo "==> creating venv $venv" >&2
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
echo "==> installing numpy and mujoco into $venv" >&2
"$py" -m pip install --quiet --disable-pip-version-check --only-binary=:all: numpy mujoco >&2

echo "==> uptime: $(uptime)" >&2
echo "==> cargo bench --bench plant_step" >&2
cargo bench --bench plant_step 2>&1 | grep -E 'plant/|time:|per-step' || true
echo "==> benches/plant_peers.py $*" >&2
"$py" benches/plant_peers.py "$@"
echo "==> uptime: $(uptime)" >&2
