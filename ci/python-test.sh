#!/usr/bin/env bash
# The Python package (python/, issue #14): builds the native module (maturin,
# dev profile) into a virtual environment under target/ci-venv-py, runs the
# pytest suite against the CLI, then the examples. Idempotent: an existing venv
# is reused, pip only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== the Python package: maturin build, pytest, examples (ci/python-test.sh)"
root=$PWD
venv=$root/target/ci-venv-py
python=${PYTHON:-python3}

if ! command -v "$python" >/dev/null 2>&1 || ! "$python" -c 'import venv, ensurepip' >/dev/null 2>&1; then
  apt-get update -q && apt-get install -y -q python3 python3-venv python3-pip
  python=python3
fi
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check maturin pytest numpy pandas matplotlib

echo "-- the CLI the tests compare against"
cargo build -q -p wallfollow --bin wallfollow
export WALLFOLLOW_BIN=$root/target/debug/wallfollow

echo "-- maturin develop (python/)"
(cd python && VIRTUAL_ENV=$venv PATH=$venv/bin:$PATH maturin develop -q)

echo "-- pytest python/tests"
"$venv/bin/python" -m pytest -q python/tests

echo "-- examples"
export MPLBACKEND=Agg
"$venv/bin/python" python/examples/fig5_mirror.py --seeds 1,2 --duration 60 --plot target/ci-fig5-mirror.png
"$venv/bin/python" python/examples/braitenberg.py --plot target/ci-braitenberg.png
