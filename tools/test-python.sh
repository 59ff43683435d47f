#!/usr/bin/env bash
# Python tests against the release binary: read-back of `.rrd` recordings
# with rerun-sdk, and (with the daemon) interop with pymavlink and MAVSDK.
# Creates .venv in the repository root if missing and installs the pinned
# requirements of tests/python/requirements*.txt and tools/requirements-package.txt,
# and the package `coreg` itself (tests/python/package). Exits non-zero on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="${COREG_VENV:-$ROOT/.venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
# The web-viewer test (tests/python/test_serve_web.py) screenshots the page
# in Debian's headless Chromium.
if [ ! -x /usr/lib/chromium/chromium ] && command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
    || echo "warning: could not install chromium; the web-viewer test will fail" >&2
fi
reqs=()
for r in tests/python/requirements*.txt tools/requirements-package.txt; do reqs+=(-r "$r"); done
"$VENV/bin/pip" install -q "${reqs[@]}"
# Same targets as tools/test-all.sh, so that after it this is a no-op (a
# --bin-only build unifies features differently and rebuilds the tree).
cargo build --release --locked --all-targets
export COREG_BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/coreg"
# The Python package (pyproject.toml) into the venv: maturin builds the
# library with the `python` feature into the same target/ (release), so only
# pyo3 and coreg compile; re-running with nothing changed is a cargo no-op.
# Build isolation off: maturin comes pinned from tools/requirements-package.txt.
PATH="$VENV/bin:$PATH" "$VENV/bin/pip" install -q --no-build-isolation --no-deps "$ROOT"
# CI=1: the Rerun CLI does not ask about analytics.
CI=1 exec "$VENV/bin/python" -m pytest -q -p no:cacheprovider --timeout 300 tests/python "$@"
