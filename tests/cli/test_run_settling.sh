#!/usr/bin/env bash
# `hopperflow run` with [case] type = settling: one sphere falling from rest in still gas through
# the coupled DEM + gas code. Terminal velocity against the drag law's own prediction (Stokes
# regime and Re ~ 20), the Stokes v(t) = v_t (1 - exp(-t/tau)), the slip seen by the sphere.
set -u
HF=${1:?usage: test_run_settling.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
PY=/usr/bin/python3

run() { # name, then --set options
  local name=$1; shift
  "$HF" run --set case.type=settling "$@" --out "$tmp/$name" >"$tmp/$name.log" 2>&1 \
    && ok || { bad "$name failed: $(cat "$tmp/$name.log")"; }
}
# Stokes regime: d = 20 um glass in air, Re 0.04; gas cells of 40 d (the sphere's own wake,
# spread over a cell, moves the gas at the sphere by ~ d/h of v_t: see docs/coupling.md)
run stokes --set particles.diameter=2e-5 --set gas.cell_size=8e-4
# the same at 10 d: the absolute velocity is 10 % high, the slip is the drag law's
run stokes10 --set particles.diameter=2e-5 --set gas.cell_size=2e-4
# Re ~ 20: a 1 mm bead of 20 kg/m^3 (expanded polystyrene) in air, cells of 20 d
run re20 --set particles.diameter=1e-3 --set particles.density=20 --set gas.cell_size=0.02

"$PY" - "$tmp" <<'PY' && ok || bad "settling results"
import csv, json, math, sys
d = sys.argv[1]
s = json.load(open(f"{d}/stokes/summary.json"))
for k in ["terminal_velocity", "relaxation_time", "terminal_velocity_drag_law"]:
    assert k in s, k
r = s["terminal_velocity"] / s["terminal_velocity_drag_law"]
print(f"Stokes (Re {s['reynolds_drag_law']:.3g}), h = 40 d: v_t / drag law = {r:.4f}")
assert abs(r - 1) < 0.03, r
# v(t) against v_t (1 - exp(-t/tau)): tau from the fit, v_t measured
vt, tau = s["terminal_velocity"], s["relaxation_time"]
rows = list(csv.DictReader(open(f"{d}/stokes/timeseries.csv")))
assert len(rows) > 100
dev = max(abs(-float(q["vz"]) - vt * (1 - math.exp(-float(q["t"]) / tau))) for q in rows) / vt
print(f"  tau fit {tau:.5g} s, v_t/g' {s['relaxation_time_drag_law']:.5g} s, "
      f"63 % at {s['relaxation_time_63']:.5g} s; largest |v - v_t (1 - exp(-t/tau))| = {dev:.4f} v_t")
assert dev < 0.02, dev
assert abs(tau / s["relaxation_time_drag_law"] - 1) < 0.05
assert abs(s["relaxation_time_63"] / tau - 1) < 0.03
s10 = json.load(open(f"{d}/stokes10/summary.json"))
print(f"h = 10 d: v_t / drag law = {s10['terminal_velocity_ratio']:.4f}, "
      f"slip / drag law = {s10['terminal_slip_ratio']:.4f}")
assert abs(s10["terminal_slip_ratio"] - 1) < 0.02
q = json.load(open(f"{d}/re20/summary.json"))
print(f"Re {q['reynolds_drag_law']:.3g}, h = 20 d: v_t / drag law = {q['terminal_velocity_ratio']:.4f}")
assert 10 < q["reynolds_drag_law"] < 100
assert abs(q["terminal_velocity_ratio"] - 1) < 0.02
PY
# bad input: a box too short for the fall, exit 2
out=$("$HF" run --set case.type=settling --set particles.diameter=2e-5 --set box.lo=0,0,0 --set box.hi=1e-3,1e-3,1e-3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "box" <<<"$out" && ok || bad "short box: rc=$rc $out"
# the [gas] keys: defaults, round trip, integer and enum checks
cfg=$("$HF" config --set gas.cell_size=0.01 --set gas.enabled=yes 2>&1)
for pat in "^enabled = yes " "^cell_size = 0.01 " "^steps_per_gas_step = auto " \
           "^superficial_velocity = 0.01 +; m/s" "^pressure = 0 +; Pa, gauge" "^solver_tolerance = 1e-08 "; do
  grep -Eq "$pat" <<<"$cfg" && ok || bad "config: no /$pat/"
done
[[ $(awk 'length($0) > 198' <<<"$cfg" | wc -l) -eq 0 ]] && ok || bad "config lines over 198 characters"
out=$("$HF" config --set gas.steps_per_gas_step=2.5 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.steps_per_gas_step = 2.5 .* must be auto or an integer" <<<"$out" && ok || bad "steps 2.5: rc=$rc $out"
out=$("$HF" config --set gas.enabled=maybe 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.enabled = 'maybe' is not valid (expected one of: no yes (or false true, off on, 0 1))" <<<"$out" && ok || bad "enabled maybe: rc=$rc $out"
out=$("$HF" config --set gas.solver_tolerance=0 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.solver_tolerance = 0 is out of range: allowed (0, 1)" <<<"$out" && ok || bad "tolerance 0: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
