#!/usr/bin/env bash
# Interop with a real third-party e-puck2 client: PyPI unifr-api-epuck 1.3.11
# (its WifiEpuck class) drives `wallfollow fake-epuck` over TCP, and
# ci/interop/unifr_epuck_test.py checks what it read and what it commanded against
# the fake's ground truth (sensors.csv, commands.csv, trajectory.csv).
#
#   ci/interop-test.sh                       # builds target/debug/wallfollow first
#   WALLFOLLOW=path/to/wallfollow ci/interop-test.sh
#   INTEROP_PORT=0 ci/interop-test.sh        # any free port instead of 1000
#
# Idempotent: the venv (target/ci-venv-interop) is made once; the package is
# installed with --no-deps (it imports torch, torchvision, cv2 and socketio at
# module level without declaring them all; the test stubs them with an import
# hook, ci/interop/stub_heavy.py) plus the two it needs, numpy and smbus2.
# The fake serves port 1000, the port the client hard-codes, when run as root
# (CI); otherwise a free port, and the test redirects the client to it.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
VENV="$TARGET/ci-venv-interop"
PKG=unifr-api-epuck
VERSION=1.3.11

say() { echo "interop-test: $*"; }
echo "== interop with a third-party e-puck2 client (ci/interop-test.sh)"

if ! command -v python3 >/dev/null; then
  say "installing python3"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || true
  apt-get install -y -qq --no-install-recommends python3 python3-venv >/dev/null
fi
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  if ! python3 -m venv "$VENV"; then
    say "python3 -m venv failed; installing python3-venv"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || true
    apt-get install -y -qq --no-install-recommends python3-venv >/dev/null
    rm -rf "$VENV"
    python3 -m venv "$VENV"
  fi
fi
PY="$VENV/bin/python"
if ! "$PY" - "$PKG" "$VERSION" <<'EOF' 2>/dev/null; then
import importlib.metadata as m, sys
assert m.version(sys.argv[1]) == sys.argv[2]
import numpy, smbus2  # noqa: F401
EOF
  say "installing $PKG==$VERSION (--no-deps), numpy, smbus2"
  "$PY" -m pip install -q --disable-pip-version-check --no-deps "$PKG==$VERSION"
  "$PY" -m pip install -q --disable-pip-version-check numpy smbus2
fi

if [ -z "${WALLFOLLOW:-}" ]; then
  cargo build -q -p wallfollow
  WALLFOLLOW="$TARGET/debug/wallfollow"
fi

WORK=$(mktemp -d /tmp/wallfollow-interop.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
PORT_ARGS=()
if [ -n "${INTEROP_PORT:-}" ]; then
  PORT_ARGS=(--port "$INTEROP_PORT")
fi
say "$PKG $VERSION against $WALLFOLLOW fake-epuck"
PYTHONDONTWRITEBYTECODE=1 timeout 300 "$PY" ci/interop/unifr_epuck_test.py --wallfollow "$WALLFOLLOW" \
  --scenario scenarios/ir-leader.toml --work "$WORK" "${PORT_ARGS[@]}"
