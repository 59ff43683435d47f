#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs what the tests need
# and runs every test. Safe to re-run; idempotent set-up.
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
cargo test --release --locked -- --test-threads 2
