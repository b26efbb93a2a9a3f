#!/usr/bin/env bash
# The replay viewer in a real browser (issue #13, item 6): node's unit tests of
# the page's JavaScript, then an end-to-end test of the replays of paper-fig5
# and convoy-10 in headless Debian Chromium driven by playwright-core
# (crates/view/tests/browser/e2e.js). Installs what it lacks: chromium (apt),
# playwright-core (npm, into target/browser-test). Idempotent; fails loudly.
# WALLFOLLOW_BLESS=1 also writes the fig5 screenshot to docs/img/viewer.png.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-$PWD/target}
work=$target/browser-test

echo "== node --test (the viewer's JavaScript)"
command -v node >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm; }
node --test crates/view/web/test/

echo "== chromium and playwright-core"
if ! command -v chromium >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
mkdir -p "$work"
if [ ! -f "$work/node_modules/playwright-core/package.json" ]; then
  npm install --prefix "$work" --no-audit --no-fund --silent playwright-core@1
fi

echo "== replays of paper-fig5 and convoy-10"
cargo build -q -p wallfollow
bin=$target/debug/wallfollow
runs=$work/runs
rm -rf "$runs"
mkdir -p "$runs"
"$bin" run scenarios/paper-fig5.toml --out "$runs/paper-fig5" --no-plots >/dev/null
"$bin" run scenarios/convoy-10.toml --out "$runs/convoy-10" --no-plots >/dev/null
"$bin" view "$runs/paper-fig5"
"$bin" view "$runs/convoy-10"

echo "== end-to-end test in headless Chromium"
NODE_PATH=$work/node_modules CHROMIUM=$(command -v chromium) \
  node --max-old-space-size=4096 crates/view/tests/browser/e2e.js "$runs/paper-fig5" "$runs/convoy-10"
