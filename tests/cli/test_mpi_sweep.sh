#!/usr/bin/env bash
# The sweep across MPI ranks: `mpirun -np 2 hopperflow sweep --preset tiny --ranks-per-run 1`
# splits the ranks into two groups, each running its share of the runs (the longest first)
# in its own process, from the plain sweep's bed: sweep.csv holds the same rows as the plain
# sweep's (every run on one thread gives bitwise the same numbers; the plain sweep's first
# run, alone on two threads, within three combined errors), and the figures. A rerun skips
# what is done; bad --ranks-per-run is refused with status 2. The runs in gas on one group of
# 2 ranks (--ranks-per-run 2) within three combined errors of the plain sweep's. About 90 s.
set -u
HF=${1:?usage: test_mpi_sweep.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive

"$HF" sweep --preset tiny --gas both --jobs 2 --threads 1 --out "$tmp/plain" >/dev/null 2>"$tmp/e1" \
  && ok || { bad "plain sweep failed"; tail -5 "$tmp/e1"; }
mkdir -p "$tmp/mpi" && cp -r "$tmp/plain/bed" "$tmp/mpi/"
"${MPIRUN[@]}" -np 2 "$HF" sweep --preset tiny --gas both --threads 1 --ranks-per-run 1 \
  --out "$tmp/mpi" >"$tmp/o2" 2>"$tmp/e2" && ok || { bad "sweep under mpirun failed"; tail -5 "$tmp/e2"; }
grep -q "sweep: 4 runs on 2 groups of 1 rank" "$tmp/e2" && ok || bad "no groups: $(head -3 "$tmp/e2")"
# both groups ran runs
grep -q "sweep: group 0: s = " "$tmp/e2" && grep -q "sweep: group 1: s = " "$tmp/e2" && ok || bad "a group ran nothing: $(cat "$tmp/e2")"
for f in sweep.csv fig6a.png fig6b.png fig7.png fig3.png; do
  [[ -s $tmp/mpi/$f ]] && ok || bad "$f missing"
done
/usr/bin/python3 - "$tmp/plain/sweep.csv" "$tmp/mpi/sweep.csv" <<'PY' && ok || bad "rows differ"
import csv, math, sys
a, b = (list(csv.DictReader(open(p))) for p in sys.argv[1:3])
assert len(a) == len(b) == 4, (a, b)
for x, y in zip(a, b):
    assert (x["scale"], x["gas"]) == (y["scale"], y["gas"]), (x, y)
    if x["scale"] == "0.001" and x["gas"] == "1":  # the plain sweep ran it on two threads
        e = math.hypot(float(x["flow_rate_stderr"]), float(y["flow_rate_stderr"]))
        assert abs(float(x["flow_rate"]) - float(y["flow_rate"])) < 3 * e, (x, y)
        continue
    for k in x:
        if k != "wall_seconds":
            assert x[k] == y[k], (k, x, y)
print("the same rows under mpirun -np 2 --ranks-per-run 1")
PY
"${MPIRUN[@]}" -np 2 "$HF" sweep --preset tiny --gas both --threads 1 --ranks-per-run 1 \
  --out "$tmp/mpi" >/dev/null 2>"$tmp/e3" && ! grep -q "group .: s = " "$tmp/e3" && ok || bad "rerun ran again: $(cat "$tmp/e3")"
# one group of 2 ranks, the runs in gas on both (the particles split, the gas replicated),
# from the same bed: within three combined errors of the plain sweep's
mkdir -p "$tmp/g2" && cp -r "$tmp/plain/bed" "$tmp/g2/"
"${MPIRUN[@]}" -np 2 "$HF" sweep --preset tiny --gas on --threads 1 --ranks-per-run 2 \
  --out "$tmp/g2" >/dev/null 2>"$tmp/e4" && grep -q "2 runs on 1 groups of 2 ranks" "$tmp/e4" \
  && ok || bad "gas runs on 2 ranks each: $(tail -3 "$tmp/e4")"
/usr/bin/python3 - "$tmp/plain/sweep.csv" "$tmp/g2/sweep.csv" <<'PY' && ok || bad "gas rows on 2 ranks a run"
import csv, math, sys
a, b = (list(csv.DictReader(open(p))) for p in sys.argv[1:3])
a = [x for x in a if x["gas"] == "1"]
assert len(a) == len(b) == 2, (a, b)
for x, y in zip(a, b):
    assert (x["scale"], x["gas"]) == (y["scale"], y["gas"]), (x, y)
    e = math.hypot(float(x["flow_rate_stderr"]), float(y["flow_rate_stderr"]))
    assert abs(float(x["flow_rate"]) - float(y["flow_rate"])) < 3 * e, (x, y)
PY
out=$("${MPIRUN[@]}" -np 2 "$HF" sweep --preset tiny --ranks-per-run 3 --out "$tmp/x" 2>&1); rc=$?
grep -q "ranks-per-run 3: allowed a divisor of the MPI ranks (2)" <<<"$out" && ok || bad "ranks-per-run 3: rc=$rc $out"
out=$("$HF" sweep --preset tiny --ranks-per-run 2 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "it needs mpirun" <<<"$out" && ok || bad "without mpirun: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
