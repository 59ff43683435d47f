#!/usr/bin/env bash
# Interop tests of `coreg serve` against the real clients (pymavlink 2.4.50,
# MAVSDK-Python via mavsdk-grpc 4.0.5). Creates .venv in the repo root if
# missing, installs the pinned requirements, builds the release binary and
# runs pytest on tests/python. Exits non-zero on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="${COREG_VENV:-$ROOT/.venv}"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/pip" install -q -r tests/python/requirements-interop.txt
cargo build --release --bin coreg
export COREG_BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/coreg"
exec "$VENV/bin/python" -m pytest -q --timeout 180 tests/python "$@"
