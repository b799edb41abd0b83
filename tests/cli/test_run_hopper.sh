#!/usr/bin/env bash
# `hopperflow run` on a small, soft hopper (D0 = 6 d, D = H = 12 d, about 1500 particles,
# max overlap 1 % so the step is long): the files it promises, exact particle bookkeeping,
# a steady window with an error bar, VTK that VTK reads, pictures, and bad input refused.
set -u
HF=${1:?usage: test_run_hopper.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
small=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
       --set particles.max_overlap=0.01 --threads 1)

"$HF" run "${small[@]}" --out "$tmp/run" >"$tmp/out" 2>"$tmp/err" && ok || { bad "run failed"; tail -5 "$tmp/err"; }
grep -q "^flow rate        Q = " "$tmp/out" && grep -q "^Beverloo C" "$tmp/out" && ok || bad "summary in words: $(cat "$tmp/out")"
for f in summary.json timeseries.csv profile.csv slice.csv hopper.pvd walls.vtp discharge.png profile.png slice.png; do
  [[ -s $tmp/run/$f ]] || { bad "$f missing"; continue; }
  ok
done
/usr/bin/python3 - "$tmp/run" <<'PY' && ok || bad "summary content"
import csv, json, math, sys
d = sys.argv[1]
s = json.load(open(f"{d}/summary.json"))
for k in ["flow_rate", "flow_rate_stderr", "steady_start", "steady_end", "solid_fraction_hemisphere",
          "bulk_density_hemisphere", "beverloo_C", "Q_beverloo", "particles_initial",
          "particles_discharged", "particles_remaining", "max_overlap_fraction", "steps", "dt",
          "wall_seconds", "particle_steps_per_second"]:
    assert k in s and s[k] is not None, k
# every particle is accounted for, exactly
assert s["particles_initial"] == s["particles_discharged"] + s["particles_remaining"] + s["particles_removed_elsewhere"]
assert s["particles_removed_elsewhere"] == 0
# all discharged particles crossed the plane (the removal is below it)
assert s["particles_through_plane"] >= s["particles_discharged"]
assert 0 < s["flow_rate_stderr"] < 0.1 * s["flow_rate"]
assert 0 < s["steady_start"] < s["steady_end"]
assert 0.2 < s["solid_fraction_hemisphere"] < 0.65
assert abs(s["bulk_density_hemisphere"] - 2700 * s["solid_fraction_hemisphere"]) < 1e-9
# the mass through the plane over the window agrees with the rate (the series is consistent)
ts = list(csv.DictReader(open(f"{d}/timeseries.csv")))
t = [float(r["t"]) for r in ts]; m = [float(r["discharged_mass"]) for r in ts]
i0 = min(range(len(t)), key=lambda i: abs(t[i] - s["steady_start"]))
i1 = min(range(len(t)), key=lambda i: abs(t[i] - s["steady_end"]))
q = (m[i1] - m[i0]) / (t[i1] - t[i0])
assert abs(q - s["flow_rate"]) < 1e-6 * s["flow_rate"], (q, s["flow_rate"])
# the mass through the plane at the end equals the particles through it
vp = math.pi / 6 * s["particle_diameter"] ** 3 * s["particle_density"]
assert abs(m[-1] - s["particles_through_plane"] * vp) < 1e-6 * m[-1]
prof = list(csv.DictReader(open(f"{d}/profile.csv")))
assert len(prof) == 12 and all(float(r["vz_mean"]) < 0 for r in prof[:8])
PY
/usr/bin/python3 "$HF_SOURCE_DIR/tools/vtk_check.py" "$tmp/run/hopper.pvd" --arrays velocity,angular_velocity,id,diameter >/dev/null && ok || bad "VTK read-back"

# `hopperflow analyse`: the plane series gives back the run's own result exactly; the flow out
# of the hopper is the same flux in steady flow (mass conservation between outlet and plane)
"$HF" analyse "$tmp/run" --json >"$tmp/plane.json" && "$HF" analyse "$tmp/run" --series outlet --json >"$tmp/outlet.json" && ok || bad "analyse failed"
/usr/bin/python3 - "$tmp/run" "$tmp/plane.json" "$tmp/outlet.json" <<'PY' && ok || bad "analyse results"
import json, math, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
p, o = json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
# (the csv holds 9 significant digits: the same to about 1e-8)
assert p["steady"] and abs(p["flow_rate"] / s["flow_rate"] - 1) < 1e-6, (p, s["flow_rate"])
assert abs(p["flow_rate_stderr"] / s["flow_rate_stderr"] - 1) < 1e-4, (p, s["flow_rate_stderr"])
assert abs(p["steady_start"] - s["steady_start"]) < 1e-7 and abs(p["steady_end"] - s["steady_end"]) < 1e-7
# everything through the plane left the hopper first
assert o["steady"] and o["mass_out"] >= p["mass_out"] > 0, (o, p)
assert abs(o["flow_rate"] - p["flow_rate"]) < 3 * math.hypot(o["flow_rate_stderr"], p["flow_rate_stderr"]), (o, p)
PY
out=$("$HF" analyse "$tmp/run" --series middle 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "allowed plane, outlet" <<<"$out" && ok || bad "analyse --series middle: rc=$rc $out"

# bad input: exit 2, nothing run
out=$("$HF" run --set hopper.diameter=200 --set hopper.fill_height=200 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "holds about 3.19e+10 particles and needs about .* GB; this machine has" <<<"$out" && ok || bad "a hopper larger than the memory: rc=$rc $out"
out=$("$HF" run --set hopper.lid_height=0.5 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "lid_height = 0.5 m must exceed" <<<"$out" && ok || bad "lid below the bed: rc=$rc $out"
out=$("$HF" run --set measure.target_error=0 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "measure.target_error = 0 is out of range" <<<"$out" && ok || bad "target_error 0: rc=$rc"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
