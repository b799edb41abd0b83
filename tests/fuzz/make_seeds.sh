#!/usr/bin/env bash
# Write the valid seeds of the fuzz corpus (tests/fuzz/<target>/seed-*) with the program
# itself: a checkpoint written while filling, one while discharging, one of a run with gas,
# a settled bed, a timeseries.csv and its summary.json, a particle CSV; the example cases.
# The invalid seeds and the regressions (bad-*, crash-*, ...) are written by hand or by the
# fuzzer and kept as they are. Run from anywhere: make_seeds.sh path/to/hopperflow
set -euo pipefail
HF=$(realpath "${1:?usage: make_seeds.sh path/to/hopperflow}")
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mkdir -p "$here"/{config,checkpoint,bed,csv,analyse}
run() { nice -n 10 "$HF" run "$here/hopper.ini" --threads 1 "$@" >"$tmp/log" 2>&1 || { cat "$tmp/log"; exit 1; }; }

run --fill-only --out "$tmp/fill"
cp "$tmp/fill/checkpoint.chk" "$here/checkpoint/seed-fill.chk"
cp "$tmp/fill/bed.chk" "$here/bed/seed-bed.chk"
run --out "$tmp/discharge"
cp "$tmp/discharge/checkpoint.chk" "$here/checkpoint/seed-discharge.chk"
cp "$tmp/discharge/timeseries.csv" "$here/analyse/seed-timeseries.csv"
# the same with the run's own summary.json after a NUL byte
{ cat "$tmp/discharge/timeseries.csv"; printf '\0'; cat "$tmp/discharge/summary.json"; } \
  > "$here/analyse/seed-timeseries-summary"
run --set gas.enabled=yes --set run.duration=0.05 --out "$tmp/gas"
cp "$tmp/gas/checkpoint.chk" "$here/checkpoint/seed-gas.chk"
cp "$tmp/gas/timeseries.csv" "$here/analyse/seed-timeseries-gas.csv"

# particles: the example, and the final state of the run with diameter and density added
cp "$src/examples/box_collision.csv" "$here/csv/seed-box_collision.csv"
head -n 20 "$tmp/discharge/final.csv" | awk -F, 'NR == 1 { print $0 ",diameter,density"; next }
  { print $0 ",0.1,2700" }' > "$here/csv/seed-final.csv"

# configurations: the examples, the fuzz hopper, and --set words after a NUL byte
for f in "$src"/examples/*.ini "$here/hopper.ini"; do
  cp "$f" "$here/config/seed-$(basename "$f")"
done
{ cat "$src/examples/default.ini"; printf '\0--set\0hopper.diameter=4\0--set=run.dt=1e-5\0--scale\0%s' 0.5; } \
  > "$here/config/seed-default-sets"
echo "make_seeds.sh: seeds written under $here"
