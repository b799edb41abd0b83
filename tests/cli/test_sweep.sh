#!/usr/bin/env bash
# `hopperflow sweep --preset tiny`: the bed, two scales (1 and 1e-3) in vacuum and in gas,
# sweep.csv with finite positive numbers, the figures, Froude similarity of the vacuum runs,
# a rung of the ladder of controls (the drag options through --set, tools/ladder.py),
# the gas slowing the discharge at 1e-3 (St about 5), the longest run alone on all threads,
# and a rerun that skips what is done.
set -u
HF=${1:?usage: test_sweep.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
"$HF" sweep --preset tiny --gas both --jobs 2 --threads 1 --out "$tmp/nested/sw" >"$tmp/out" 2>"$tmp/err" && ok || { bad "sweep failed"; tail -5 "$tmp/err"; }
for f in sweep.csv base.ini bed/bed.chk fig6a.png fig6b.png fig7.png fig3.png; do
  [[ -s $tmp/nested/sw/$f ]] && ok || bad "$f missing"
done
/usr/bin/python3 - "$tmp/nested/sw/sweep.csv" <<'PY' && ok || bad "sweep.csv content"
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 4, rows
for r in rows:
    for k in ["scale", "d", "St", "flow_rate", "flow_rate_stderr", "bulk_density_hemisphere",
              "Q_beverloo", "Q_gas", "wall_seconds"]:
        v = float(r[k]); assert math.isfinite(v) and v > 0, (k, v)
vac = [r for r in rows if r["gas"] == "0"]
gas = {float(r["scale"]): r for r in rows if r["gas"] == "1"}
a, b = sorted(vac, key=lambda r: -float(r["scale"]))
s = float(b["scale"]) / float(a["scale"])
# the same bed at both scales: Q ~ s^(5/2) within the two error bars (Froude similarity)
qa, qb = float(a["flow_rate"]), float(b["flow_rate"]) / s ** 2.5
ea, eb = float(a["flow_rate_stderr"]), float(b["flow_rate_stderr"]) / s ** 2.5
assert abs(qa - qb) < 3 * math.hypot(ea, eb), (qa, qb, ea, eb)
# in gas at s = 1e-3 the discharge is slower than in vacuum at the same scale
g = gas[float(b["scale"])]
assert float(g["flow_rate"]) + 3 * float(g["flow_rate_stderr"]) < float(b["flow_rate"]), (g, b)
assert float(g["Q_gas"]) < float(g["Q_beverloo"])
PY
# the longest run (in gas at the smallest scale) runs first, alone on both slots' threads: it
# ends before any other run starts
grep -q "s = 0.001 gas first, alone on 2 threads" "$tmp/err" && ok || bad "no alone run: $(head -3 "$tmp/err")"
/usr/bin/python3 - "$tmp/nested/sw" <<'PY' && ok || bad "the first run was not alone"
import os, sys
d = sys.argv[1]
end = os.stat(f"{d}/s0.001_gas/summary.json").st_mtime_ns
for r in ["s1_gas", "s1_vacuum", "s0.001_vacuum"]:
    assert os.stat(f"{d}/{r}/walls.vtp").st_mtime_ns >= end, r
PY
"$HF" sweep --preset tiny --gas both --threads 1 --out "$tmp/nested/sw" >/dev/null 2>"$tmp/err2" && grep -q "4 runs, 4 done already" "$tmp/err2" && ok || bad "rerun did not skip: $(cat "$tmp/err2")"
# a rung of issue 15's ladder: the drag options through the sweep's --set, from the same bed;
# tools/ladder.py reads both sweep folders as rungs (table rows, the three figures)
mkdir -p "$tmp/nested/r1/bed" && cp "$tmp/nested/sw/bed/bed.chk" "$tmp/nested/r1/bed/"
"$HF" sweep --preset tiny --gas on --scales 1e-3 --threads 1 --set gas.drag=stokes --set gas.solve=no \
  --out "$tmp/nested/r1" >/dev/null 2>"$tmp/err3" && ok || bad "ladder rung: $(tail -3 "$tmp/err3")"
/usr/bin/python3 "$HF_SOURCE_DIR/tools/ladder.py" "$tmp/nested" --hopperflow "$HF" >"$tmp/ladder.md" 2>"$tmp/ladder.err" \
  && ok || bad "ladder.py: $(tail -3 "$tmp/ladder.err")"
/usr/bin/python3 - "$tmp/nested" "$tmp/ladder.md" <<'PY' && ok || bad "ladder table"
import json, os, sys
d, md = sys.argv[1], open(sys.argv[2]).read().splitlines()
s = json.load(open(f"{d}/r1/s0.001_gas/summary.json"))
assert s["gas_drag"] == "stokes" and s["gas_solve"] is False and s["theory_alpha"] == 0
rows = [l for l in md if l.startswith("| stokes, gas at rest") or l.startswith("| difelice, PGF")]
assert len(rows) == 3, md  # the rung's run and the plain sweep's two gas runs
for f in ("fig6b_ladder.png", "fig7_ladder.png", "fig3_ladder.png"):
    assert os.path.getsize(f"{d}/{f}") > 0, f
PY
out=$("$HF" sweep --preset nosuch --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "allowed quick, paper, tiny" <<<"$out" && ok || bad "bad preset rc=$rc"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
