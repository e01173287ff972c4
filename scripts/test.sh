#!/usr/bin/env bash
# The one command that runs every test: Rust (cargo test --workspace) and Python
# (pytest against a freshly built wheel, in a project venv).
#
#   ./scripts/test.sh            # everything
#   POISE_VENV=/path ./scripts/test.sh   # use another venv location
set -euo pipefail
cd "$(dirname "$0")/.."

venv="$(realpath -m "${POISE_VENV:-.venv}")"
if [ ! -x "$venv/bin/python" ]; then
  echo "==> creating venv $venv"
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
echo "==> installing Python test dependencies"
"$py" -m pip install --quiet --disable-pip-version-check -r crates/py/requirements-test.txt

echo "==> building the wheel (maturin, release)"
rm -rf target/wheels
"$venv/bin/maturin" build --release --manifest-path crates/py/Cargo.toml --out target/wheels --interpreter "$py"
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/poise-*.whl
# The source distribution beside it (crates/py/tests/test_packaging.py checks both).
"$venv/bin/maturin" sdist --manifest-path crates/py/Cargo.toml --out target/wheels

echo "==> cargo test --workspace"
cargo test --workspace

echo "==> pytest (against the installed wheel)"
# Run from the tests folder so `import poise` finds the installed wheel, never the source tree.
(cd crates/py/tests && "$py" -m pytest -q -p no:cacheprovider .)
