#!/usr/bin/env bash
# Peer comparison (issue 3): poise's per-tick MPC QPs through PIQP, OSQP, DAQP,
# proxsuite, quadprog and Clarabel, in a separate venv (.venv-bench) so the test
# venv never sees the peers. Builds the poise wheel fresh every run.
#
#   ./scripts/bench_peers.sh                      # both scenarios, tables on stdout
#   ./scripts/bench_peers.sh --max-ticks 20 --json peers.json
#   POISE_BENCH_VENV=/path ./scripts/bench_peers.sh   # another venv location
#   POISE_BENCH_NO_BUILD=1 ./scripts/bench_peers.sh   # reuse the installed wheel
#
# Arguments are passed to benches/peers.py (see --help there).
set -euo pipefail
cd "$(dirname "$0")/.."

venv="$(realpath -m "${POISE_BENCH_VENV:-.venv-bench}")"
if [ ! -x "$venv/bin/python" ]; then
  echo "==> creating venv $venv" >&2
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
pip_install() { "$py" -m pip install --quiet --disable-pip-version-check --only-binary=:all: "$@" >&2; }
echo "==> installing numpy, scipy, maturin and the peer solvers (benches/requirements-peers.txt)" >&2
pip_install numpy scipy 'maturin>=1.7,<2'
# One peer at a time, wheels only: a peer without a wheel for this Python/platform is
# skipped here (peers.py then reports it unavailable) instead of failing the run or
# building from source.
while read -r req; do
  req="${req%%#*}"; req="${req//[[:space:]]/}"
  case "$req" in "" | numpy* | scipy*) continue ;; esac
  pip_install "$req" || echo "==> WARNING: no installable wheel for $req; peers.py will skip it" >&2
done < benches/requirements-peers.txt
"$py" -m pip list --disable-pip-version-check 2>/dev/null | grep -iE '^(numpy|scipy|maturin|piqp|osqp|daqp|proxsuite|quadprog|clarabel) ' >&2 || true

if [ -z "${POISE_BENCH_NO_BUILD:-}" ]; then
  echo "==> building the poise wheel (maturin, release)" >&2
  rm -rf target/wheels-bench
  "$venv/bin/maturin" build --release --manifest-path crates/py/Cargo.toml --out target/wheels-bench --interpreter "$py" >&2
  "$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels-bench/poise-*.whl >&2
fi

# One thread per solver (poise is single-threaded); the solvers set theirs in peers.py.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
echo "==> benches/peers.py $*" >&2
# `import poise` resolves to the installed wheel: the repo root holds no poise package.
exec "$py" benches/peers.py "$@"
