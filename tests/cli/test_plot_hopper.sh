#!/usr/bin/env bash
# tools/plot_hopper.py draws its three pictures from a run folder (here a synthetic one in
# the format src/cases/hopper.c writes; the hopper tests run it on real output).
set -eu
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 - "$tmp" <<'PY'
import json, math, random, sys
d = sys.argv[1]; random.seed(1)
D0, D, H, dp, g = 0.625, 1.5625, 1.5625, 0.0625, 9.8
RB = (D0 - 1.5 * dp) / 2
with open(f"{d}/timeseries.csv", "w") as f:
    f.write("t,discharged_mass,rate,particles_in_hopper,bed_height\n")
    m = 0.0
    for i in range(300):
        t = 0.01 * i; q = 600 * (1 - math.exp(-t / 0.1)) + random.gauss(0, 20); m += 0.01 * q
        f.write(f"{t},{m},{q},{14000 - i},{H}\n")
with open(f"{d}/profile.csv", "w") as f:
    f.write("r,r_over_RB,vz_mean,vz_stderr,samples,vz_eq13\n")
    for b in range(10):
        x = (b + 0.5) / 10; v = -math.sqrt(2 * g) * (RB * RB * (1 - x * x)) ** 0.25
        f.write(f"{x * RB},{x},{v},0.02,50,{v}\n")
with open(f"{d}/slice.csv", "w") as f:
    f.write("x,z,speed,diameter\n")
    for i in range(300):
        f.write(f"{random.uniform(-0.7, 0.7)},{random.uniform(-0.5, 1.5)},{random.random()},{dp}\n")
json.dump(dict(flow_rate=600.0, flow_rate_stderr=5.0, steady_start=0.5, steady_end=2.9,
               outlet_diameter=D0, hopper_diameter=D, fill_height=H, plane_depth=D0,
               beverloo_diameter=2 * RB, gravity=g, lid_height=1.2 * H, slice_time=1.0),
          open(f"{d}/summary.json", "w"))
PY
/usr/bin/python3 "$HF_SOURCE_DIR/tools/plot_hopper.py" "$tmp" >/dev/null
n=0
for f in discharge profile slice; do
  [[ -s $tmp/$f.png && $(stat -c %s "$tmp/$f.png") -gt 20000 ]] && n=$((n + 1)) || echo "FAIL: $f.png"
done
# a run with no steady window (summary.json holds nulls) still gets its pictures
/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
p = f"{sys.argv[1]}/summary.json"; s = json.load(open(p))
s.update(flow_rate=None, flow_rate_stderr=None, steady_start=None, steady_end=None)
json.dump(s, open(p, "w"))
PY
rm -f "$tmp"/*.png
if /usr/bin/python3 "$HF_SOURCE_DIR/tools/plot_hopper.py" "$tmp" >/dev/null && [[ -s $tmp/discharge.png ]]; then
  n=$((n + 1))
else
  echo "FAIL: no pictures without a steady window"
fi
echo "$n passed, $((4 - n)) failed"
[[ $n -eq 4 ]]
