#!/usr/bin/env bash
# The API references: `cargo doc` for the crates and pdoc for the Python package (from
# the installed wheel's docstrings and its type stubs), into target/doc/.
#
#   ./scripts/docs.sh          # target/doc/poise/index.html (Rust), target/doc/python/poise.html
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(realpath -m "${POISE_VENV:-.venv}")"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
py="$venv/bin/python"

echo "==> cargo doc (Rust API)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

echo "==> the wheel"
"$py" -m pip install --quiet --disable-pip-version-check maturin "pdoc>=14"
rm -rf target/wheels
"$venv/bin/maturin" build --release --manifest-path crates/py/Cargo.toml --out target/wheels --interpreter "$py"
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall target/wheels/poise-*.whl

echo "==> pdoc (Python API)"
(cd target && "$py" -m pdoc --docformat google --output-directory doc/python poise)
echo "Rust: target/doc/poise/index.html   Python: target/doc/python/poise.html"
