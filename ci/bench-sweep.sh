#!/usr/bin/env bash
# Sweep benchmark of docs/campaigns.md (a benchmark, not a test): the 200 runs of
# sweeps/bench-fig5-200.toml (paper Fig. 5, 120 s each) with --jobs 1 and --jobs 2,
# alternated REPS times so that load from other processes hits both alike.
# Prints, per job count, the wall time of the whole command (process start to
# exit) as min and median, the speed-up, and the sweep's overhead: the whole
# command's wall time minus the time spent inside the simulations (timing.csv's
# sim_s, summed), per run and relative to a run's own time, with --jobs 1.
#
#   ci/bench-sweep.sh [REPS]        # default 5
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${1:-5}
cargo build -q --release -p wallfollow
BIN=target/release/wallfollow
SPEC=sweeps/bench-fig5-200.toml
OUT=$(mktemp -d /tmp/wallfollow-bench.XXXXXX)
trap 'rm -rf "$OUT"' EXIT

now() { date +%s.%N; }
# CPU seconds used by the whole machine so far (all CPUs, /proc/stat, 100 ticks a second)
busy() { awk '/^cpu / { printf "%.2f", ($2 + $3 + $4 + $7 + $8 + $9) / 100 }' /proc/stat; }
echo "machine: $(nproc) CPUs; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
: >"$OUT/times"
for rep in $(seq "$REPS"); do
  for jobs in 1 2; do
    rm -rf "$OUT/run"
    b0=$(busy)
    t0=$(now)
    /usr/bin/time -f "%U %S" -o "$OUT/cpu" "$BIN" sweep "$SPEC" --out "$OUT/run" --jobs "$jobs" >/dev/null
    t1=$(now)
    b1=$(busy)
    sim=$(awk -F, 'NR > 1 { s += $5 } END { printf "%.6f", s }' "$OUT/run/timing.csv")
    runs=$(($(wc -l <"$OUT/run/timing.csv") - 1))
    wall=$(echo "$t1 - $t0" | bc -l)
    # CPU seconds other processes used meanwhile, as a share of the machine's capacity
    other=$(awk -v b0="$b0" -v b1="$b1" -v w="$wall" -v n="$(nproc)" '{ printf "%.3f", (b1 - b0 - $1 - $2) / (w * n) }' "$OUT/cpu")
    echo "$jobs $wall $sim $runs $other" >>"$OUT/times"
    echo "rep $rep jobs $jobs: $(echo "$wall" | cut -c1-6) s wall, $sim s simulating ($runs runs); other processes used $(awk -v o="$other" 'BEGIN { printf "%.0f", o * 100 }')% of the CPUs"
  done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"

stat() { # jobs column [max share of other processes] -> "min median"
  awk -v j="$1" -v c="$2" -v q="${3:-2}" '$1 == j && $5 <= q { print $c }' "$OUT/times" | sort -g |
    awk '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2; printf "%.3f %.3f", v[1], m }'
}
read -r min1 med1 <<<"$(stat 1 2)"
read -r min2 med2 <<<"$(stat 2 2)"
echo "--jobs 1: wall min $min1 s, median $med1 s"
echo "--jobs 2: wall min $min2 s, median $med2 s"
echo "speed-up --jobs 2 vs 1: $(echo "$min1 / $min2" | bc -l | cut -c1-4)x (min), $(echo "$med1 / $med2" | bc -l | cut -c1-4)x (median)"
# the same over the quiet repetitions only: other processes used < 5% of the CPUs
quiet1=$(awk '$1 == 1 && $5 < 0.05' "$OUT/times" | wc -l)
quiet2=$(awk '$1 == 2 && $5 < 0.05' "$OUT/times" | wc -l)
if [ "$quiet1" -gt 0 ] && [ "$quiet2" -gt 0 ]; then
  read -r qmin1 qmed1 <<<"$(stat 1 2 0.05)"
  read -r qmin2 qmed2 <<<"$(stat 2 2 0.05)"
  echo "quiet repetitions (other processes < 5% of the CPUs): --jobs 1: $quiet1, median $qmed1 s; --jobs 2: $quiet2, median $qmed2 s; speed-up $(echo "$qmed1 / $qmed2" | bc -l | cut -c1-4)x (median)"
else
  echo "no quiet repetitions of both job counts (other processes used >= 5% of the CPUs): speed-up unreliable"
fi
# overhead with --jobs 1: per repetition (wall - sum sim_s) / runs, then the median
awk '$1 == 1 { printf "%.6f %.6f\n", ($2 - $3) / $4, $3 / $4 }' "$OUT/times" | sort -g |
  awk '{ o[NR] = $1; s[NR] = $2 } END {
    m = (NR % 2) ? o[(NR + 1) / 2] : (o[NR / 2] + o[NR / 2 + 1]) / 2
    t = 0; for (i = 1; i <= NR; i++) t += s[i]; t /= NR
    printf "overhead (--jobs 1, median): %.3f ms per run = %.1f%% of a run (%.2f ms simulating)\n", m * 1e3, 100 * m / t, t * 1e3 }'
