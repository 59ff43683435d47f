#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs what the tests need
# and runs every test: the Rust suite, the headless (no-Rerun) build, and the
# Python tests against the real clients (pymavlink, MAVSDK, rerun-sdk).
# Safe to re-run; the set-up is idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."

# Figures need a TTF font (plotters draws text with ab_glyph).
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq fonts-dejavu-core >/dev/null
  else
    echo "warning: DejaVuSans.ttf missing (apt-get install fonts-dejavu-core); figure tests will fail" >&2
  fi
fi

# One release build of everything (tests and binaries share the profile, so
# the dependency tree is compiled once).
cargo build --release --all-targets --locked
cargo test --release --locked

# The core must keep building without the Rerun SDK.
cargo check --release --locked --no-default-features --lib --bins

# Python tests (Rerun read-back, pymavlink and MAVSDK interop) in a local venv.
bash tools/test-python.sh
