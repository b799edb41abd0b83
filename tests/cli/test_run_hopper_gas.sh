#!/usr/bin/env bash
# The hopper with interstitial gas (gas.enabled = yes) on a small soft hopper (D0 = 6 d,
# D = H = 12 d, about 1500 particles), all runs from one settled bed:
#   - at s = 1e-3 (St about 5): the gas volume flux up through the outlet balances the solid
#     volume flux down (alpha = -1) within 10 %; the gas volume in the domain changes by minus
#     its net boundary outflow (to the pressure solver's tolerance); gas flows up through the
#     bed (outlet pressure above the headspace's); the gas slows the discharge against the
#     vacuum run of the same bed at the same scale; gas files, VTK grids VTK reads, gas.png;
#   - at s = 1 (St about 1.5e5) the gas changes Q by less than the combined error bar;
#   - interrupted while discharging with gas, the resumed run ends bitwise identical;
#   - gas.depth_below too shallow for the removal plane is refused with status 2.
set -u
HF=${1:?usage: test_run_hopper_gas.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
S=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
   --set particles.max_overlap=0.01 --threads 1 --set output.vtk_interval=0.02)

"$HF" run "${S[@]}" --fill-only --out "$tmp/bed" >/dev/null 2>&1 && ok || bad "fill"
B=(--bed "$tmp/bed/bed.chk")
"$HF" run "${S[@]}" "${B[@]}" --scale 1e-3 --set gas.enabled=yes --set output.vtk_interval=2e-4 \
  --out "$tmp/g3" >"$tmp/g3.out" 2>&1 && ok || { bad "gas run at 1e-3"; tail -5 "$tmp/g3.out"; }
"$HF" run "${S[@]}" "${B[@]}" --scale 1e-3 --set output.vtk=no --set output.plots=no \
  --out "$tmp/v3" >/dev/null 2>&1 && ok || bad "vacuum run at 1e-3"
"$HF" run "${S[@]}" "${B[@]}" --set gas.enabled=yes --set output.vtk=no --set output.plots=no \
  --out "$tmp/g0" >/dev/null 2>&1 && ok || bad "gas run at 1"
"$HF" run "${S[@]}" "${B[@]}" --set output.vtk=no --set output.plots=no \
  --out "$tmp/v0" >/dev/null 2>&1 && ok || bad "vacuum run at 1"
for f in gas_slice.csv gas.png hopper.pvd; do
  [[ -s $tmp/g3/$f ]] && ok || bad "$f missing"
done
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "gas physics"
import json, math, sys
t = sys.argv[1]
g3, v3, g0, v0 = (json.load(open(f"{t}/{r}/summary.json")) for r in ("g3", "v3", "g0", "v0"))
assert g3["gas"] and not v3["gas"]
for k in ["gas_volume_flux_outlet", "solid_volume_flux_outlet", "bed_pressure_drop",
          "gas_volume_balance_rel", "stokes_number", "Q_gas_theory", "gas_cells"]:
    assert k in g3 and g3[k] is not None, k
# sealed hopper: gas in through the outlet replaces the solid that leaves (alpha = -1)
r = g3["gas_volume_flux_outlet"] / g3["solid_volume_flux_outlet"]
assert 0.9 < r < 1.1, r
assert abs(g3["gas_solid_flux_ratio"] + r) < 1e-12
# Eq. (39) summed over the domain: the balance holds to the solver tolerance (1e-8 relative
# per step), far below any physical flux
assert g3["gas_volume_balance_rel"] < 1e-6, g3["gas_volume_balance_rel"]
# gas flows up through the bed, from the outlet to the headspace
assert g3["pressure_outlet"] > g3["pressure_headspace"] and g3["bed_pressure_drop"] > 0
# the solid flux through the outlet is the mass flux over the particle density
q = g3["solid_volume_flux_outlet"] * g3["particle_density"]
assert abs(q / g3["flow_rate"] - 1) < 0.1, (q, g3["flow_rate"])
# St ~ 5: the gas slows the discharge by more than the error bars
d = v3["flow_rate"] - g3["flow_rate"]
assert d > 3 * math.hypot(v3["flow_rate_stderr"], g3["flow_rate_stderr"]), (v3["flow_rate"], g3["flow_rate"])
# St ~ 1e5: no effect within the error bars
d0 = abs(v0["flow_rate"] - g0["flow_rate"])
assert d0 < 3 * math.hypot(v0["flow_rate_stderr"], g0["flow_rate_stderr"]), (v0["flow_rate"], g0["flow_rate"])
assert g0["stokes_number"] > 1e4 and 1 < g3["stokes_number"] < 20
PY
/usr/bin/python3 "$HF_SOURCE_DIR/tools/vtk_check.py" "$tmp/g3/hopper.pvd" --arrays velocity \
  --gas-arrays velocity,superficial_velocity,voidage,pressure >/dev/null && ok || bad "gas VTK read-back"

# restart with the gas, interrupted while discharging
R=("${S[@]}" --scale 1e-3 --set gas.enabled=yes --set run.duration=0.08
   --set output.vtk=no --set output.plots=no)
"$HF" run "${R[@]}" "${B[@]}" --out "$tmp/ra" >/dev/null 2>&1 && ok || bad "reference run"
timeout --preserve-status -s INT 4 "$HF" run "${R[@]}" "${B[@]}" --out "$tmp/rb" >"$tmp/rb.out" 2>&1; rc=$?
if [[ $rc -eq 0 ]] && grep -q "resume with" "$tmp/rb.out"; then
  "$HF" run "${R[@]}" --restart "$tmp/rb/checkpoint.chk" --out "$tmp/rb" >/dev/null 2>&1 || bad "resume"
  cmp -s "$tmp/ra/final.csv" "$tmp/rb/final.csv" && cmp -s "$tmp/ra/timeseries.csv" "$tmp/rb/timeseries.csv" \
    && cmp -s "$tmp/ra/gas_slice.csv" "$tmp/rb/gas_slice.csv" && ok || bad "resumed gas run differs"
else
  bad "interrupt: rc=$rc $(tail -2 "$tmp/rb.out")"
fi
# a gas checkpoint does not resume a vacuum run
out=$("$HF" run "${R[@]}" --set gas.enabled=no --restart "$tmp/rb/checkpoint.chk" --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && ok || bad "gas checkpoint into vacuum: rc=$rc"

out=$("$HF" run "${S[@]}" --set gas.enabled=yes --set gas.depth_below=0.3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.depth_below = 0.3 m: the gas domain must reach below" <<<"$out" && ok || bad "shallow domain: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
