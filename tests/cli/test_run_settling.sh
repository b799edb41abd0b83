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
# issue 15: 50 um, 2000 kg/m^3 in air with everything else auto (cells of 160 d), under each
# drag law, and with the gas held at rest (gas.solve = no: no buoyancy either)
for law in difelice stokes difelice_paper; do
  run "d50_$law" --set particles.diameter=50e-6 --set particles.density=2000 --set gas.drag=$law
done
run d50_still --set particles.diameter=50e-6 --set particles.density=2000 --set gas.solve=no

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
# The drag laws' own terminal velocities, computed here from the summary's inputs (not from the
# code's prediction), by bisection on c(v) v = W, with c the law's F / v (docs/coupling.md):
#   difelice:       (pi/8) d eta eps^(1-chi) (24 + 3 sqrt(Re) + 0.42 Re), Re = rho d eps v / eta
#   difelice_paper: (pi/8) d eta eps^(2-chi) (27 + 0.42 Re),               Re = rho d v / eta
#   stokes:         3 pi eta d, so v_t = rho_p d^2 g (1 - rho/rho_p) / (18 eta) in closed form
# W = (rho_p - rho) V g with the pressure-gradient force (buoyancy), rho_p V g without it.
# Tolerance of the gas-solved runs, TOL = 1e-3 (inside the issue's 0.5 %): the run ends at
# 8 tau, and the last 5 % of it, [7.6, 8] tau, averages -exp(-t/tau) to -4.1e-4 for a linear
# drag (less for the nonlinear laws, which relax faster); the sphere's self-induced gas velocity
# at h = 160 d is estimated at 2.2e-4 of v_t (docs/coupling.md, measured 3.9e-4); the voidage
# at the sphere, 1 - 1e-7, changes eps^(1-chi) by 3e-7. Sum 8e-4 < 1e-3.
# gas.solve = no: the exponential drag update has v_t as its exact fixed point, the run is
# 24 tau (transient in the tail exp(-22.8) = 1.3e-10) and the law's root is to 1e-13: 1e-8.
PY_LAWS=$(cat <<'PY2'
import json, math, sys
def chi(re):
    return 3.7 - 0.65 * math.exp(-0.5 * (1.5 - math.log10(re)) ** 2) if re > 0 else 3.7
def coeff(law, rho, eta, d, eps, v):
    if law == "stokes":
        return 3 * math.pi * eta * d
    if law == "difelice":
        re = rho * d * eps * v / eta
        return math.pi / 8 * d * eta * eps ** (1 - chi(re)) * (24 + 3 * math.sqrt(re) + 0.42 * re)
    re = rho * d * v / eta
    return math.pi / 8 * d * eta * eps ** (2 - chi(re)) * (27 + 0.42 * re)
def vt_law(s, g=9.8, eps=None):
    law, d, rp, rho, eta = (s["gas_drag"], s["particle_diameter"], s["particle_density"],
                            s["gas_density"], s["gas_viscosity"])
    eps = s["voidage_at_particle"] if eps is None else eps
    W = (rp - rho if s["pressure_gradient_force"] else rp) * math.pi * d ** 3 / 6 * g
    lo, hi = 0.0, 1.0
    while coeff(law, rho, eta, d, eps, hi) * hi < W:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if coeff(law, rho, eta, d, eps, mid) * mid < W else (lo, mid)
    return 0.5 * (lo + hi)
PY2
)
"$PY" - "$tmp" <<PY && ok || bad "issue 15: the 50 um sphere under each drag law"
import json, math, sys
$PY_LAWS
d = sys.argv[1]
TOL = 1e-3
for law in ["difelice", "stokes", "difelice_paper"]:
    s = json.load(open(f"{d}/d50_{law}/summary.json"))
    assert s["gas_drag"] == law and s["gas_solve"] is True and s["pressure_gradient_force"] is True
    assert abs(s["cell_size_over_d"] - 160) < 1e-9, s["cell_size_over_d"]
    v = vt_law(s)
    if law == "stokes":  # the closed form too
        rp, rho = s["particle_density"], s["gas_density"]
        vs = rp * s["particle_diameter"] ** 2 * 9.8 * (1 - rho / rp) / (18 * s["gas_viscosity"])
        assert abs(v / vs - 1) < 1e-12, (v, vs)
    e = s["terminal_velocity"] / v - 1
    print(f"d = 50 um, {law}: v_t = {s['terminal_velocity']:.6g} m/s, law {v:.6g} m/s, "
          f"error {e:+.2e} (tolerance {TOL:g}); code's prediction / here - 1 = "
          f"{s['terminal_velocity_drag_law'] / vt_law(s, eps=1.0) - 1:+.1e} (eps = 1)")
    assert abs(e) < TOL, (law, e)
    assert abs(s["terminal_velocity_drag_law"] / vt_law(s, eps=1.0) - 1) < 1e-9
s = json.load(open(f"{d}/d50_still/summary.json"))
assert s["gas_solve"] is False and s["pressure_gradient_force"] is False and s["gas_steps"] == 0
assert s["voidage_at_particle"] == 1.0 and s["gas_velocity_at_particle"] == 0.0
v = vt_law(s)
e = s["terminal_velocity"] / v - 1
print(f"d = 50 um, gas.solve = no: v_t = {s['terminal_velocity']:.10g} m/s, law without "
      f"buoyancy {v:.10g} m/s, error {e:+.2e} (tolerance 1e-8)")
assert abs(e) < 1e-8, e
PY
# bad input: a box too short for the fall, exit 2
out=$("$HF" run --set case.type=settling --set particles.diameter=2e-5 --set box.lo=0,0,0 --set box.hi=1e-3,1e-3,1e-3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "box" <<<"$out" && ok || bad "short box: rc=$rc $out"
# a grid beyond the machine's memory, exit 2 at once
out=$(timeout 60 "$HF" run --set case.type=settling --set particles.diameter=5e-5 --set gas.cell_size=1e-4 --set box.lo=0,0,0 --set box.hi=0.1,0.1,0.1 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "settling: 1e+09 gas cells of gas.cell_size = 0.0001 m and 1 particles need about" <<<"$out" && ok || bad "grid beyond memory: rc=$rc $out"
# gas cells below 2 d: the gas dragged along would outrun the auto box's allowance, exit 2
out=$("$HF" run --set case.type=settling --set particles.diameter=5e-5 --set gas.cell_size=5e-5 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.cell_size = 5e-05 m (1 d) is out of range .* allowed >= 0.0001 m (2 d)" <<<"$out" && ok || bad "cell 1 d: rc=$rc $out"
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
