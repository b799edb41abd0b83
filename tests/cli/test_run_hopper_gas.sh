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
#   - gas.depth_below too shallow for the removal plane is refused with status 2;
#   - inside the hemisphere the gas rises against the falling solid; the sample interval in gas
#     follows the measured rate (doubled, a sample holds about as much as a vacuum sample);
#   - with the gas held at rest and Stokes drag (gas.solve = no, gas.drag = stokes) there is no
#     gas flux, and Q over Eq. (25) at alpha = 0 equals the vacuum run's C over pi/5.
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
"$HF" run "${S[@]}" "${B[@]}" --scale 1e-3 --set gas.enabled=yes --set gas.drag=stokes \
  --set gas.solve=no --set output.vtk=no --set output.plots=no \
  --out "$tmp/r1" >/dev/null 2>&1 && ok || bad "gas at rest with Stokes drag at 1e-3"
"$HF" run "${S[@]}" "${B[@]}" --set output.vtk=no --set output.plots=no \
  --out "$tmp/v0" >/dev/null 2>&1 && ok || bad "vacuum run at 1"
for f in gas_slice.csv gas.png hopper.pvd; do
  [[ -s $tmp/g3/$f ]] && ok || bad "$f missing"
done
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "gas physics"
import json, math, sys
t = sys.argv[1]
g3, v3, g0, v0, r1 = (json.load(open(f"{t}/{r}/summary.json")) for r in ("g3", "v3", "g0", "v0", "r1"))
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
# inside the hemisphere the gas rises while the solid falls (the theory assumes alpha = -1
# there; the measurement is the mean flux densities over the hemisphere, docs/results.md)
assert g3["hemisphere_solid_flux"] < 0 < g3["hemisphere_gas_flux"], g3["hemisphere_gas_flux"]
assert -1.5 < g3["hemisphere_alpha"] < -0.3, g3["hemisphere_alpha"]
assert g3["hemisphere_slip"] > 0 and g3["gas_drag"] == "difelice" and g3["gas_solve"]
# the sample interval follows the measured rate: Eq. (25) overestimates the rate here, so
# the interval doubled, and a sample holds at least about half the particles a vacuum sample
# holds by the estimate of the rule (Eq. 1, C = pi/5, rho_b = 0.6 rho_p, over 0.01
# sqrt(D0/g)); the rule reads the outflow over the second half of the run, the steady
# window's rate at the plane differs from it by a few errors: 20 % margin
assert g3["sample_interval_doublings"] >= 1 and v3["sample_interval_doublings"] == 0
m_est = (math.pi / 5 * 0.6 * g3["particle_density"] * math.sqrt(g3["gravity"])
         * g3["beverloo_diameter"] ** 2.5 * 0.01 * math.sqrt(g3["outlet_diameter"] / g3["gravity"]))
assert g3["flow_rate"] * g3["sample_interval"] > 0.5 * 0.8 * m_est, (g3["sample_interval"], m_est)
# gas held at rest (gas.solve = no): no gas flux anywhere, the theory's alpha = 0; with the
# theory's own drag (Stokes, Eq. 15) the rate lies where the vacuum run lies against
# Eq. (14): Q / Eq. (25, alpha = 0) over C / (pi / 5), within the two runs' errors and the
# few per cent by which that ratio moves with St (docs/results.md's first rung: 15 %)
assert r1["gas_drag"] == "stokes" and not r1["gas_solve"] and not r1["pressure_gradient_force"]
assert r1["hemisphere_gas_flux"] == 0 and r1["gas_volume_flux_outlet"] == 0 and r1["theory_alpha"] == 0
assert r1["hemisphere_slip_ratio"] == 1.0 or abs(r1["hemisphere_slip_ratio"] - 1) < 1e-12
# the force measured on the hemisphere's particles: Stokes drag alone is 3 pi eta d times the
# mean slip (linear: exact to round-off); Di Felice's at voidage ~0.57 plus the pressure-gradient
# force is several times that
assert abs(r1["hemisphere_force_over_stokes"] - 1) < 1e-9, r1["hemisphere_force_over_stokes"]
assert g3["hemisphere_force_over_stokes"] > 2, g3["hemisphere_force_over_stokes"]
assert g3["hemisphere_pressure_gradient_force"] > 0 < g3["hemisphere_drag_force"]
ratio = (r1["flow_rate"] / r1["Q_gas_theory"]) / (v3["beverloo_C"] / (math.pi / 5))
assert abs(ratio - 1) < 0.15, ratio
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
# a gas grid larger than the memory is refused before the fill, with the estimate
out=$("$HF" run "${S[@]}" --set gas.enabled=yes --set gas.cell_size=2e-4 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 && ! -e "$tmp/x/bed.chk" ]] && grep -q "cells of gas.cell_size = 0.0002 m with the particles need about .* GB; this machine has" <<<"$out" && ok || bad "gas grid beyond the memory: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
