#!/usr/bin/env bash
# particles.contact_model = hertz_mindlin (issue 20) through `hopperflow run`:
# - the box case: two glass spheres (Chung & Ooi's test 1 material, 4.8e10 Pa, nu 0.2) meet
#   head on at +-1 m/s with e = 0.5, and a third falls onto the floor with the wall's e = 0.9:
#   the rebound speeds in final.csv give both restitutions within 1 %; the summary names the
#   law, the modulus, the Rayleigh time and which bound set dt;
# - the small hopper of test_run_hopper.sh with the modulus auto: exact particle bookkeeping,
#   the largest overlap near its target, and the flow rate of the linear law within three
#   combined standard errors (Beverloo's law does not know the contact law);
# - the fluidised bed's plateau with the Hertz law, within 2 % of the bed's weight;
# - bad input refused with status 2: a key of the other law.
set -u
HF=${1:?usage: test_run_hertz.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

cat >"$tmp/pair.csv" <<'CSV'
x,y,z,vx,vy,vz,wx,wy,wz,diameter,density
0.03,0.05,0.05,1,0,0,0,0,0,0.02,2800
0.0501,0.05,0.05,-1,0,0,0,0,0,0.02,2800
0.05,0.03,0.0105,0,0,-0.5,0,0,0,0.02,2800
CSV
cat >"$tmp/box.ini" <<'INI'
[case]
type = box
[box]
lo = 0 0 0
hi = 0.1 0.1 0.1
walls = zlo
[particles]
file = pair.csv
contact_model = hertz_mindlin
youngs_modulus = 4.8e10
poisson_ratio = 0.2
restitution = 0.5
friction = 0.3
[walls]
restitution = 0.9
[run]
gravity = 0 0 0
duration = 0.002
INI
"$HF" run "$tmp/box.ini" --out "$tmp/box" >"$tmp/box.out" 2>&1 && ok || { bad "box run failed"; tail -5 "$tmp/box.out"; }
grep -q "Hertz-Mindlin E = 4.8e+10 Pa" "$tmp/box.out" && ok || bad "the run line names the law: $(cat "$tmp/box.out")"
/usr/bin/python3 - "$tmp/box" <<'PY' && ok || bad "box restitution"
import csv, json, sys
d = sys.argv[1]
s = json.load(open(f"{d}/summary.json"))
assert s["contact_model"] == "hertz_mindlin" and s["youngs_modulus"] == 4.8e10, s
assert s["dt_bound"] in ("hertz", "rayleigh") and s["rayleigh_time"] > 0
assert s["stiffness"] == 0
rows = {int(r["id"]): r for r in csv.DictReader(open(f"{d}/final.csv"))}
e_pair = (float(rows[1]["vx"]) - float(rows[0]["vx"])) / 2.0
e_wall = float(rows[2]["vz"]) / 0.5
print(f"pair e = {e_pair:.5f} (0.5), wall e = {e_wall:.5f} (0.9), dt = {s['dt']:.3g} s "
      f"({s['dt_bound']} bound, t_R = {s['rayleigh_time']:.3g} s)")
assert abs(e_pair / 0.5 - 1) < 0.01, e_pair
assert abs(e_wall / 0.9 - 1) < 0.01, e_wall
PY

small=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
       --set particles.max_overlap=0.01 --set output.vtk=no --set output.plots=no --threads 1)
"$HF" run "${small[@]}" --out "$tmp/lin" >"$tmp/lin.out" 2>&1 && ok || { bad "linear run failed"; tail -5 "$tmp/lin.out"; }
"$HF" run "${small[@]}" --set particles.contact_model=hertz_mindlin --out "$tmp/hz" >"$tmp/hz.out" 2>&1 && ok || { bad "hertz run failed"; tail -5 "$tmp/hz.out"; }
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "hertz hopper"
import json, math, sys
d = sys.argv[1]
l = json.load(open(f"{d}/lin/summary.json"))
h = json.load(open(f"{d}/hz/summary.json"))
assert h["contact_model"] == "hertz_mindlin" and h["youngs_modulus_auto"] and l["contact_model"] == "linear"
assert h["particles_initial"] == h["particles_discharged"] + h["particles_remaining"] + h["particles_removed_elsewhere"]
assert h["particles_removed_elsewhere"] == 0
assert h["max_overlap_fraction"] < 0.03, h["max_overlap_fraction"]
q0, e0, q1, e1 = l["flow_rate"], l["flow_rate_stderr"], h["flow_rate"], h["flow_rate_stderr"]
z = (q1 - q0) / math.hypot(e0, e1)
print(f"linear Q = {q0:.4g} +- {e0:.2g}, Hertz-Mindlin Q = {q1:.4g} +- {e1:.2g} kg/s ({z:+.1f} "
      f"combined errors); largest overlap {h['max_overlap_fraction']:.4f} d; E = {h['youngs_modulus']:.3g} Pa")
assert abs(z) < 3, z
PY

out=$("$HF" run "${small[@]}" --set particles.contact_model=hertz_mindlin --set particles.stiffness=1e5 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "particles.stiffness = 100000 (--set particles.stiffness=1e5) cannot apply to particles.contact_model = hertz_mindlin" <<<"$out" && ok || bad "stiffness with hertz: rc=$rc $out"
out=$("$HF" run "${small[@]}" --set particles.poisson_ratio=0.6 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "particles.poisson_ratio = 0.6 is out of range: allowed \[0, 0.5\]" <<<"$out" && ok || bad "poisson 0.6: rc=$rc $out"
# the fluidised bed's plateau (test_run_fluidised_bed.sh's bed) with the Hertz law: the
# pressure drop is the bed's buoyant weight per area within 2 %
source "$(dirname "$0")/small_fluidised_bed.sh"
"$HF" run "${small_fluidised_bed[@]}" --set particles.contact_model=hertz_mindlin --out "$tmp/fb" >"$tmp/fb.out" 2>&1 && ok || { bad "fluidised bed failed"; tail -5 "$tmp/fb.out"; }
/usr/bin/python3 - "$tmp/fb" <<'PY' && ok || bad "hertz plateau"
import json, math, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
assert s["contact_model"] == "hertz_mindlin"
d, n = s["particle_diameter"], s["particles"]
W = (s["particle_density"] - s["gas_density"]) * s["gravity"] * n * math.pi * d**3 / 6 / s["column_area"]
r = s["pressure_drop"] / W
print(f"fluidised bed, Hertz-Mindlin: dp / W = {r:.4f}, floor {s['floor_load_per_area']:.3g} Pa")
assert abs(r - 1) < 0.02, r
PY
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
