#!/usr/bin/env bash
# Rigid-body dynamics benchmarks (issue 5): the criterion bench `rbd` (poise-wbc in
# Rust, G1 floating base), then benches/rbd_peers.py (Pinocchio's Python calls
# against poise.Robot, same robot and configurations) with the criterion medians in
# its table. Uses a venv with `pin` (PyPI) and the freshly built wheel.
#
#   ./scripts/bench_rbd.sh                          # everything, table on stdout
#   ./scripts/bench_rbd.sh --calls 50000 --json rbd.json
#   POISE_RBD_VENV=/path ./scripts/bench_rbd.sh     # another venv (default .venv-pin)
#   POISE_BENCH_NO_BUILD=1 ./scripts/bench_rbd.sh   # reuse the installed wheel
#   POISE_RBD_NO_CRITERION=1 ./scripts/bench_rbd.sh # skip cargo bench
#
# Arguments are passed to benches/rbd_peers.py (see --help there).
set -euo pipefail
cd "$(dirname "$0")/.."

venv="$(realpath -m "${POISE_RBD_VENV:-.venv-pin}")"
if [ ! -x "$venv/bin/python" ]; then
  echo "==> creating venv $venv" >&2
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
echo "==> installing numpy, maturin and pin (Pinocchio) into $venv" >&2
"$py" -m pip install --quiet --disable-pip-version-check --only-binary=:all: numpy 'maturin>=1.7,<2' 'pin==4.1.0' >&2

if [ -z "${POISE_BENCH_NO_BUILD:-}" ]; then
  echo "==> building the poise wheel (maturin, release)" >&2
  rm -rf target/wheels-rbd
  "$venv/bin/maturin" build --release --manifest-path crates/py/Cargo.toml --out target/wheels-rbd --interpreter "$py" >&2
  "$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels-rbd/poise-*.whl >&2
fi

if [ -z "${POISE_RBD_NO_CRITERION:-}" ]; then
  echo "==> cargo bench --bench rbd" >&2
  cargo bench --bench rbd >&2
fi

echo "==> benches/rbd_peers.py $*" >&2
# `import poise` resolves to the installed wheel: the repo root holds no poise package.
exec "$py" benches/rbd_peers.py "$@"
