#!/usr/bin/env bash
# A conical hopper (hopper.cone_half_angle, issue 20) on the small, soft hopper of
# test_run_hopper.sh (D0 = 6 d, D = H = 12 d): the bed lies inside the cone; a 30 degree cone
# discharges faster than the flat base, by more than three combined standard errors (steep
# hoppers flow faster: Rose & Tanaka's factor is 1.21 at theory.cone_angle = 45); exact
# particle bookkeeping; the summary's angle keys; walls.vtp with the cone; the gas runs in it;
# and bad input refused with status 2 (the angle's range, a cone taller than the fill, a flat
# bed loaded into a cone).
set -u
HF=${1:?usage: test_run_cone.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
small=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
       --set particles.max_overlap=0.01 --threads 1)

"$HF" run "${small[@]}" --out "$tmp/flat" >"$tmp/flat.out" 2>"$tmp/flat.err" && ok || { bad "flat run failed"; tail -5 "$tmp/flat.err"; }
"$HF" run "${small[@]}" --set hopper.cone_half_angle=30 --out "$tmp/cone" >"$tmp/cone.out" 2>"$tmp/cone.err" && ok || { bad "cone run failed"; tail -5 "$tmp/cone.err"; }
grep -q "hopper-angle factor F = 1.2" "$tmp/cone.out" && ok || bad "the run prints the correlation: $(cat "$tmp/cone.out")"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "cone against flat"
import json, math, sys
d = sys.argv[1]
f = json.load(open(f"{d}/flat/summary.json"))
c = json.load(open(f"{d}/cone/summary.json"))
assert f["cone_half_angle"] == 90 and f["hopper_angle_factor"] == 1
assert c["cone_half_angle"] == 30
assert abs(c["hopper_angle_factor"] - 3 ** 0.175) < 1e-12, c["hopper_angle_factor"]
assert abs(c["Q_beverloo_hopper"] - c["hopper_angle_factor"] * c["Q_beverloo"]) < 1e-9 * c["Q_beverloo"]
for s in (f, c):
    assert s["particles_initial"] == s["particles_discharged"] + s["particles_remaining"] + s["particles_removed_elsewhere"]
    assert s["particles_removed_elsewhere"] == 0
# the cone holds fewer particles: its volume below the cylinder is a frustum
assert c["particles_initial"] < f["particles_initial"], (c["particles_initial"], f["particles_initial"])
q0, e0, q1, e1 = f["flow_rate"], f["flow_rate_stderr"], c["flow_rate"], c["flow_rate_stderr"]
diff = (q1 - q0) / math.hypot(e0, e1)
print(f"flat Q = {q0:.4g} +- {e0:.2g}, 30 deg cone Q = {q1:.4g} +- {e1:.2g} kg/s: "
      f"{q1 / q0:.3f} times, {diff:.1f} combined errors; Rose-Tanaka {c['hopper_angle_factor']:.3f}")
assert diff > 3, diff
PY
# the settled bed inside the cone: every centre at least a radius, less the run's largest
# overlap, inside the cone's surface
"$HF" run "${small[@]}" --set hopper.cone_half_angle=30 --bed "$tmp/cone/bed.chk" --set run.max_steps=1 --out "$tmp/bed" >"$tmp/bed.out" 2>&1 && ok || bad "run from the cone's bed: $(tail -3 "$tmp/bed.out")"
/usr/bin/python3 - "$tmp/bed" <<'PY' && ok || bad "the bed inside the cone"
import csv, json, math, sys
t = math.radians(30); R0 = 0.375 / 2; R = 0.75 / 2; zc = (R - R0) / math.tan(t)
rows = list(csv.DictReader(open(f"{sys.argv[1]}/final.csv")))
assert len(rows) > 500
worst = 1e9
for r in rows:
    x, y, z = float(r["x"]), float(r["y"]), float(r["z"])
    a = 0.0625 / 2  # (monodisperse; final.csv has no diameter yet)
    if z > zc:
        continue
    rho = math.hypot(x, y)
    s = -(rho - R0) * math.cos(t) + z * math.sin(t)  # distance inside the cone's surface
    worst = min(worst, s / a)
# (the wall overlaps by at most the run's largest overlap, a fraction of d)
ov = json.load(open(f"{sys.argv[1]}/summary.json"))["max_overlap_fraction"]
print(f"the closest centre is {worst:.4f} radii inside the cone; the largest overlap {ov:.4f} d")
assert worst >= 1 - 2 * ov - 1e-9 and ov < 0.02, (worst, ov)
PY
grep -c "<DataArray" "$tmp/cone/walls.vtp" >/dev/null && ok || bad "walls.vtp"
# the gas in the cone (a short discharge)
"$HF" run "${small[@]}" --set hopper.cone_half_angle=30 --bed "$tmp/cone/bed.chk" --set gas.enabled=yes --scale 1e-3 --set run.max_steps=600 --out "$tmp/gas" >"$tmp/gas.out" 2>&1 && ok || bad "the gas in the cone: $(tail -3 "$tmp/gas.out")"
# bad input
for v in 0 95 -10 abc; do
  "$HF" run "${small[@]}" --set hopper.cone_half_angle=$v --out "$tmp/x" >"$tmp/x.out" 2>&1
  rc=$?
  [[ $rc -eq 2 ]] && grep -q "hopper.cone_half_angle" "$tmp/x.out" && ok || bad "cone_half_angle=$v: status $rc, $(cat "$tmp/x.out")"
done
"$HF" run "${small[@]}" --set hopper.cone_half_angle=10 --out "$tmp/x" >"$tmp/x.out" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "hopper.cone_half_angle = 10 degrees makes the cone" "$tmp/x.out" && ok || bad "a cone taller than the fill: status $rc, $(cat "$tmp/x.out")"
"$HF" run "${small[@]}" --set hopper.cone_half_angle=30 --bed "$tmp/flat/bed.chk" --out "$tmp/x" >"$tmp/x.out" 2>&1
rc=$?
[[ $rc -eq 2 ]] && grep -q "cone_half_angle = 90 degrees" "$tmp/x.out" && ok || bad "a flat bed into a cone: status $rc, $(cat "$tmp/x.out")"
echo "test_run_cone: $passes passed, $fails failed"
[[ $fails -eq 0 ]]
