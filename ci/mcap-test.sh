#!/usr/bin/env bash
# MCAP export, read back by an independent reader (issue #13, docs/mcap.md):
# runs paper-fig5 (shortened) and convoy-10, exports each twice with
# `wallfollow export RUN_DIR --mcap FILE`, checks that the two files are
# byte-identical, and checks each against the run's CSV files with the PyPI
# `mcap` package (ci/mcap/check_mcap.py). Idempotent: the venv lives in
# target/ci-venv-mcap and is reused; the runs go to target/ci-mcap.
set -euo pipefail
cd "$(dirname "$0")/.."

target=${CARGO_TARGET_DIR:-target}
venv="$target/ci-venv-mcap"
if ! "$venv/bin/python" -c "import mcap.reader, zstandard" >/dev/null 2>&1; then
  echo "-- venv $venv with the PyPI mcap package"
  rm -rf "$venv"
  if ! python3 -m venv "$venv"; then
    # Debian's python3 needs its venv module from a package of its own
    apt-get update -q && apt-get install -y -q python3-venv
    rm -rf "$venv"
    python3 -m venv "$venv"
  fi
  "$venv/bin/pip" install -q --disable-pip-version-check mcap
fi
"$venv/bin/python" -c "import mcap; print('-- python mcap', mcap.__version__)" 2>/dev/null || true

cargo build -q -p wallfollow
bin="$target/debug/wallfollow"
out="$target/ci-mcap"
rm -rf "$out"
mkdir -p "$out"

"$bin" run scenarios/paper-fig5.toml --out "$out/fig5" --set experiment.duration_s=30 --no-plots
"$bin" run scenarios/convoy-10.toml --out "$out/convoy-10" --set experiment.duration_s=30 --no-plots

for run in fig5 convoy-10; do
  "$bin" export "$out/$run" --mcap "$out/$run.mcap"
  "$bin" export "$out/$run" --mcap "$out/$run.again.mcap"
  cmp "$out/$run.mcap" "$out/$run.again.mcap" || { echo "$run: two exports differ" >&2; exit 1; }
  "$venv/bin/python" ci/mcap/check_mcap.py "$out/$run" "$out/$run.mcap"
done
