#!/usr/bin/env bash
# Size distributions (particles.size_distribution, issue 20) on the small hopper of
# test_run_hopper.sh (D0 = 6 d, D = H = 12 d):
# - uniform by mass, spread 0.3: the settled bed (final.csv of a run stopped at the opening)
#   holds diameters within d50 (1 -+ 0.3), many different, whose mass-median is d50 within 5 %
#   (a bed of ~1800 particles: its sampling error is about 1.5 %); the summary names the
#   distribution and its mass-weighted mean; the whole discharge keeps exact bookkeeping;
#   slice.csv carries diameter and density;
# - final.csv reads back as a box case's particle file;
# - a size table: only its classes appear, in about their number fractions;
# - the tiny sweep with a distribution and Hertz-Mindlin keeps Froude similarity;
# - the gas columns: a fixed bed and a fluidised bed poured with a distribution;
# - bad input refused with status 2, naming the key or the file and line.
set -u
HF=${1:?usage: test_run_psd.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
small=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
       --set particles.max_overlap=0.01 --set output.vtk=no --set output.plots=no --threads 1)
u=(--set particles.size_distribution=uniform --set particles.size_spread=0.3)

"$HF" run "${small[@]}" "${u[@]}" --set run.max_steps=1 --out "$tmp/bed" >"$tmp/bed.out" 2>&1 && ok || { bad "bed run failed"; tail -5 "$tmp/bed.out"; }
grep -q "the mass-weighted mean of the uniform sizes 0.04375 to 0.08125 m, median 0.0625 m" "$tmp/bed.out" && ok || bad "the run line: $(grep 'run:' "$tmp/bed.out")"
/usr/bin/python3 - "$tmp/bed" <<'PY' && ok || bad "the polydisperse bed"
import csv, json, sys
d = sys.argv[1]
s = json.load(open(f"{d}/summary.json"))
assert s["size_distribution"] == "uniform" and s["size_spread"] == 0.3, s
assert abs(s["particle_diameter_median"] - 0.0625) < 1e-15 and abs(s["particle_diameter"] - 0.0625) < 1e-12
rows = list(csv.DictReader(open(f"{d}/final.csv")))
ds = sorted(float(r["diameter"]) for r in rows)
assert len(rows) == s["particles_initial"] > 1000
assert ds[0] >= 0.0625 * 0.7 * (1 - 1e-12) and ds[-1] <= 0.0625 * 1.3 * (1 + 1e-12), (ds[0], ds[-1])
assert len(set(ds)) > 0.9 * len(ds)
m3 = [x ** 3 for x in ds]; tot = sum(m3); c = 0.0
for x, m in zip(ds, m3):
    c += m
    if c >= 0.5 * tot:
        med = x
        break
vs = sum(3.141592653589793 / 6 * x ** 3 for x in ds)
print(f"bed: {len(ds)} particles, {ds[0]:.4g} to {ds[-1]:.4g} m, mass-median {med:.5g} m (d50 0.0625), "
      f"solid fraction {s['bed_solid_fraction']:.4f}")
assert abs(med / 0.0625 - 1) < 0.05, med
assert all(abs(float(r["density"]) - 2700) < 1e-9 for r in rows)
PY
# bench dem times that bed (--bed): all its particles, its size ratio
out=$("$HF" bench dem --bed "$tmp/bed/final.csv" --settle 10 --steps 20 2>&1); rc=$?
n=$(($(wc -l <"$tmp/bed/final.csv") - 1))
[[ $rc -eq 0 ]] && grep -q "bench dem: $n particles" <<<"$out" && grep -q "(ratio 1.8" <<<"$out" && ok || bad "bench --bed on the polydisperse bed: rc=$rc $out"
# final.csv is a box case's particle file (at the hopper's stiffness: the bed's overlaps are
# those of its soft springs)
kn=$(/usr/bin/python3 -c "import json; print(repr(json.load(open('$tmp/bed/summary.json'))['stiffness']))")
cat >"$tmp/box.ini" <<INI
[case]
type = box
[box]
lo = -1 -1 -0.1
hi = 1 1 2
walls = zlo
[particles]
file = $tmp/bed/final.csv
stiffness = $kn
[run]
duration = 1e-4
INI
"$HF" run "$tmp/box.ini" --out "$tmp/box" >"$tmp/box.out" 2>&1 && ok || { bad "final.csv as a box case's particles"; tail -3 "$tmp/box.out"; }
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "box from final.csv"
import json, sys, csv
t = sys.argv[1]
s = json.load(open(f"{t}/box/summary.json"))
n = len(list(csv.DictReader(open(f"{t}/bed/final.csv"))))
assert s["particles_in"] == n, (s["particles_in"], n)
PY
# the discharge with the distribution: exact bookkeeping, slice.csv's columns
"$HF" run "${small[@]}" "${u[@]}" --out "$tmp/run" >"$tmp/run.out" 2>&1 && ok || { bad "discharge failed"; tail -5 "$tmp/run.out"; }
head -1 "$tmp/run/slice.csv" | grep -qx "x,z,speed,diameter,density" && ok || bad "slice.csv header: $(head -1 "$tmp/run/slice.csv")"
/usr/bin/python3 - "$tmp/run" <<'PY' && ok || bad "polydisperse discharge"
import json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
assert s["particles_initial"] == s["particles_discharged"] + s["particles_remaining"] + s["particles_removed_elsewhere"]
assert s["particles_removed_elsewhere"] == 0
assert s["flow_rate"] > 0 and s["flow_rate_rel_err"] < 0.1
print(f"uniform 0.3: Q = {s['flow_rate']:.4g} +- {s['flow_rate_stderr']:.2g} kg/s, C = {s['beverloo_C']:.4f}")
PY
# a size table: only its classes, in about their number fractions
printf 'diameter,mass_fraction\n0.05,0.3\n0.0625,0.4\n0.075,0.3\n' >"$tmp/sizes.csv"
"$HF" run "${small[@]}" --set particles.size_distribution=table --set particles.size_table="$tmp/sizes.csv" --set run.max_steps=1 --out "$tmp/tab" >"$tmp/tab.out" 2>&1 && ok || { bad "table run failed"; tail -5 "$tmp/tab.out"; }
/usr/bin/python3 - "$tmp/tab" <<'PY' && ok || bad "table bed"
import csv, sys
rows = list(csv.DictReader(open(f"{sys.argv[1]}/final.csv")))
ds = [round(float(r["diameter"]), 12) for r in rows]
assert set(ds) == {0.05, 0.0625, 0.075}, set(ds)
w = {0.05: 0.3 / 0.05 ** 3, 0.0625: 0.4 / 0.0625 ** 3, 0.075: 0.3 / 0.075 ** 3}
tot = sum(w.values())
for k, v in w.items():
    f = ds.count(k) / len(ds)
    print(f"class {k}: number fraction {f:.3f} (table {v / tot:.3f})")
    assert abs(f - v / tot) < 0.06, (k, f, v / tot)
PY

# the tiny sweep with a distribution and Hertz-Mindlin: the bed at scale 1 rescaled to 1e-3,
# Froude similarity of the two rates within three combined errors
"$HF" sweep --preset tiny --gas off --jobs 1 --threads 1 --set particles.contact_model=hertz_mindlin "${u[@]}" --out "$tmp/sw" >"$tmp/sw.out" 2>&1 && ok || { bad "sweep failed"; tail -5 "$tmp/sw.out"; }
/usr/bin/python3 - "$tmp/sw/sweep.csv" <<'PY' && ok || bad "sweep rows"
import csv, math, sys
rows = sorted(csv.DictReader(open(sys.argv[1])), key=lambda r: -float(r["scale"]))
assert len(rows) == 2, rows
a, b = rows
s = float(b["scale"]) / float(a["scale"])
qa, ea = float(a["flow_rate"]), float(a["flow_rate_stderr"])
qb, eb = float(b["flow_rate"]) / s ** 2.5, float(b["flow_rate_stderr"]) / s ** 2.5
z = (qb - qa) / math.hypot(ea, eb)
print(f"sweep: Q(1) = {qa:.4g} +- {ea:.2g}, Q(1e-3) / s^2.5 = {qb:.4g} +- {eb:.2g} ({z:+.1f} errors)")
assert abs(z) < 3, z
PY
# the gas columns pour the distribution too. The fixed bed (lognormal 0.15, 2 mm, Re ~ 10):
# its bed.csv holds the sizes, the summary's means are the bed's own (mass-weighted sum d^4 /
# sum d^3, Sauter sum d^3 / sum d^2), the simulated pressure drop is the model's at each
# sphere's own size and voidage within 5 % (as for equal spheres, test_run_fixed_bed.sh), and
# the bed read back through particles.file gives the same pressure drop
fb=(--set case.type=fixed_bed --set particles.diameter=2e-3 --set particles.max_overlap=0.01
    --set particles.size_distribution=lognormal --set box.lo=0,0,0 --set box.hi=0.0128,0.0128,0.04
    --set gas.cell_size=0.0064 --set gas.superficial_velocity=0.075 --threads 1)
"$HF" run "${fb[@]}" --out "$tmp/fb" >"$tmp/fb.out" 2>&1 && ok || { bad "fixed bed with sizes failed"; tail -5 "$tmp/fb.out"; }
grep -q "spheres of .* to .* m (mass-weighted mean .* m, Sauter .* m)" "$tmp/fb.out" && ok || bad "fixed bed line: $(head -1 "$tmp/fb.out")"
fbfile=("${fb[@]/particles.size_distribution=lognormal/particles.size_distribution=mono}")
"$HF" run "${fbfile[@]}" --set particles.file="$tmp/fb/bed.csv" --out "$tmp/fb2" >"$tmp/fb2.out" 2>&1 && ok || { bad "fixed bed from its bed.csv failed"; tail -5 "$tmp/fb2.out"; }
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "polydisperse fixed bed"
import csv, json, math, sys
t = sys.argv[1]
s = json.load(open(f"{t}/fb/summary.json"))
ds = [float(r["diameter"]) for r in csv.DictReader(open(f"{t}/fb/bed.csv"))]
assert len(ds) == s["particles"] and len(set(ds)) > 0.9 * len(ds)
lo, hi = 2e-3 * math.exp(-0.45), 2e-3 * math.exp(0.45)
assert lo * (1 - 1e-12) <= min(ds) and max(ds) <= hi * (1 + 1e-12), (min(ds), max(ds))
d43 = sum(x**4 for x in ds) / sum(x**3 for x in ds)
d32 = sum(x**3 for x in ds) / sum(x**2 for x in ds)
assert s["size_distribution"] == "lognormal" and s["particle_diameter_median"] == 2e-3
assert abs(s["particle_diameter"] / d43 - 1) < 1e-12 and abs(s["particle_diameter_sauter"] / d32 - 1) < 1e-12
assert s["particle_diameter_min"] == min(ds) and s["particle_diameter_max"] == max(ds)
print(f"fixed bed: {len(ds)} spheres {min(ds):.4g} to {max(ds):.4g} m, d43 {d43:.5g}, d32 {d32:.5g} m; "
      f"dp / model {s['ratio_model']:.4f}, / Ergun at d32 {s['ratio_ergun']:.4f}")
assert abs(s["ratio_model"] - 1) < 0.05, s["ratio_model"]
r = json.load(open(f"{t}/fb2/summary.json"))
assert r["size_distribution"] == "file" and r["particles"] == s["particles"]
assert abs(r["pressure_drop"] / s["pressure_drop"] - 1) < 1e-6, (r["pressure_drop"], s["pressure_drop"])
PY
# the fluidised bed (uniform 0.15, 0.1 mm sand as test_run_fluidised_bed.sh, U = 0.025 m/s,
# 1.35 times the model's U_mf at the Sauter mean and about its U_mf for the largest): the
# momentum balance (pressure drop + the floor's load) against the buoyant weight of the bed's
# own sizes, read from bed.vtp, within 1 %; the pressure drop alone within 2 %
source "$(dirname "$0")/small_fluidised_bed.sh"
"$HF" run "${small_fluidised_bed[@]}" --set particles.size_distribution=uniform --out "$tmp/fl" >"$tmp/fl.out" 2>&1 && ok || { bad "fluidised bed with sizes failed"; tail -5 "$tmp/fl.out"; }
/usr/bin/python3 - "$tmp/fl" <<'PY' && ok || bad "polydisperse fluidised bed"
import json, math, re, struct, sys
d = sys.argv[1]
s = json.load(open(f"{d}/summary.json"))
raw = open(f"{d}/bed.vtp", "rb").read()
off = int(re.search(rb'Name="diameter"[^>]*offset="(\d+)"', raw).group(1))
base = raw.index(b"<AppendedData encoding=\"raw\">") + len(b"<AppendedData encoding=\"raw\">")
base = raw.index(b"_", base) + 1 + off
nb = struct.unpack_from("<Q", raw, base)[0]
ds = struct.unpack_from(f"<{nb // 8}d", raw, base + 8)
assert len(ds) == s["particles"] and min(ds) >= 0.85e-4 * (1 - 1e-12) and max(ds) <= 1.15e-4 * (1 + 1e-12)
W = (s["particle_density"] - s["gas_density"]) * s["gravity"] * sum(math.pi / 6 * x**3 for x in ds) / s["column_area"]
r = s["pressure_drop"] / W
b = (s["pressure_drop"] + s["floor_load_per_area"]) / W
print(f"fluidised bed: {len(ds)} particles {min(ds):.4g} to {max(ds):.4g} m, dp / weight {r:.4f}, "
      f"(dp + floor) / weight {b:.4f} (summary {s['momentum_balance']:.4f})")
assert abs(W / s["bed_weight_per_area"] - 1) < 1e-12
assert abs(b - 1) < 0.01, b
assert abs(r - 1) < 0.02, r
PY
out=$("$HF" run "${small[@]}" --set particles.size_spread=0.2 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "particles.size_spread = 0.2 (--set particles.size_spread=0.2) cannot apply to particles.size_distribution = mono" <<<"$out" && ok || bad "spread with mono: rc=$rc $out"
out=$("$HF" run "${small[@]}" --set particles.size_distribution=lognormal --set particles.size_spread=0.3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "a ratio of 6.05: allowed up to 5" <<<"$out" && ok || bad "ratio 6: rc=$rc $out"
out=$("$HF" run "${small[@]}" --set particles.size_distribution=table --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "needs particles.size_table" <<<"$out" && ok || bad "table without file: rc=$rc $out"
printf 'diameter,mass_fraction\n0.05,0.3\n0.06,-1\n' >"$tmp/bad.csv"
out=$("$HF" run "${small[@]}" --set particles.size_distribution=table --set particles.size_table="$tmp/bad.csv" --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "bad.csv:3: mass_fraction = '-1' is not valid" <<<"$out" && ok || bad "bad table: rc=$rc $out"
out=$("$HF" run "$tmp/box.ini" --set particles.size_distribution=uniform --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "cannot apply to case.type = box with particles.file: the sizes come from the file" <<<"$out" && ok || bad "box with a distribution: rc=$rc $out"
out=$("$HF" run --set case.type=settling --set particles.size_distribution=uniform --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "cannot apply to case.type = settling: a single sphere" <<<"$out" && ok || bad "settling with a distribution: rc=$rc $out"
out=$("$HF" run "${fb[@]}" --set particles.file="$tmp/fb/bed.csv" --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "cannot apply to case.type = fixed_bed with particles.file: the sizes come from the file" <<<"$out" && ok || bad "fixed bed file with a distribution: rc=$rc $out"
out=$("$HF" run "${small[@]}" --bed "$tmp/bed/bed.chk" --set run.max_steps=1 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "the bed was made for particles.size_distribution = uniform" <<<"$out" && ok || bad "poly bed into mono: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
