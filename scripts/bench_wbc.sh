#!/usr/bin/env bash
# Whole-body QP tick benchmarks (issue 5): the Rust bench `wbc_tick` (every
# backend, by stage), then benches/wbc_peers.py (placo's DynamicsSolver against
# poise.WholeBodyController on the same G1 tasks, one run). Uses a venv with
# `placo` (PyPI) and the freshly built wheel.
#
#   ./scripts/bench_wbc.sh                          # everything, tables on stdout
#   ./scripts/bench_wbc.sh --ticks 5000 --json wbc.json
#   POISE_WBC_VENV=/path ./scripts/bench_wbc.sh     # another venv (default .venv-wbc)
#   POISE_BENCH_NO_BUILD=1 ./scripts/bench_wbc.sh   # reuse the installed wheel
#   POISE_WBC_NO_RUST=1 ./scripts/bench_wbc.sh      # skip cargo bench
#
# Arguments are passed to benches/wbc_peers.py (see --help there).
set -euo pipefail
cd "$(dirname "$0")/.."

venv="$(realpath -m "${POISE_WBC_VENV:-.venv-wbc}")"
if [ ! -x "$venv/bin/python" ]; then
  echo "==> creating venv $venv" >&2
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
echo "==> installing numpy, maturin and placo into $venv" >&2
"$py" -m pip install --quiet --disable-pip-version-check --only-binary=:all: numpy 'maturin>=1.7,<2' 'placo==0.10.2' >&2

if [ -z "${POISE_BENCH_NO_BUILD:-}" ]; then
  echo "==> building the poise wheel (maturin, release)" >&2
  rm -rf target/wheels-wbc
  "$venv/bin/maturin" build --release --manifest-path crates/py/Cargo.toml --out target/wheels-wbc --interpreter "$py" >&2
  "$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels-wbc/poise-*.whl >&2
fi

echo "==> uptime: $(uptime)" >&2
if [ -z "${POISE_WBC_NO_RUST:-}" ]; then
  echo "==> cargo bench --bench wbc_tick" >&2
  cargo bench --bench wbc_tick
fi

echo "==> benches/wbc_peers.py $*" >&2
# `import poise` resolves to the installed wheel: the repo root holds no poise package.
exec "$py" benches/wbc_peers.py "$@"
