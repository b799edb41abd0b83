#!/usr/bin/env bash
# The hopper with gas on several MPI ranks (issue 17; oversubscribed on two cores): the small
# soft hopper of test_run_hopper_gas.sh at s = 1e-3 (St about 5), all runs from one settled
# bed. The particles are split over the ranks, the gas is on every rank (the ranks share its
# work, hypre's distributed solve on 3; the solid volumes and the drag are summed over the
# ranks):
#   - on 2 ranks the flow rate equals the one-rank run's within three combined standard errors
#     (independent draws from one bed; see test_mpi_hopper.sh),
#     and the sealed hopper's gas balance (gas up through the outlet = solid down) holds
#     within 10 % as on one rank, with the gas volume balance to the solver's tolerance;
#   - on 3 ranks the same flow rate, the particles kept (initial = discharged + remaining +
#     removed elsewhere) and gas VTK frames written once (rank 0);
#   - the same 2 ranks twice: bitwise the same;
#   - stopped at a sample and resumed on the same 2 ranks: bitwise the run never stopped;
#     resumed on 3 ranks and on 1 (the particles decomposed afresh, the coupling's state
#     merged): to the end, with the flow rate within three combined errors and the gas
#     balance as before.
set -u
HF=${1:?usage: test_mpi_hopper_gas.sh path/to/hopperflow}
tmp=$(mktemp -d); [[ -n ${KEEP:-} ]] || trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
S=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
   --set particles.max_overlap=0.01 --threads 1 --set output.plots=no --set output.vtk=no)

"$HF" run "${S[@]}" --fill-only --out "$tmp/bed" >/dev/null 2>&1 && ok || bad "fill"
R=("${S[@]}" --scale 1e-3 --set gas.enabled=yes)   # (a restart reads no bed)
G=("${R[@]}" --bed "$tmp/bed/bed.chk")
"$HF" run "${G[@]}" --out "$tmp/g1" >"$tmp/g1.out" 2>&1 && ok || bad "one rank: $(tail -3 "$tmp/g1.out")"
"${MPIRUN[@]}" -np 2 "$HF" run "${G[@]}" --out "$tmp/g2" >"$tmp/g2.out" 2>&1 && ok || bad "2 ranks: $(tail -3 "$tmp/g2.out")"
"${MPIRUN[@]}" -np 3 "$HF" run "${G[@]}" --set output.vtk=yes --set output.vtk_interval=0.02 \
  --out "$tmp/g3" >"$tmp/g3.out" 2>&1 && ok || bad "3 ranks: $(tail -3 "$tmp/g3.out")"
grep -q "^gas theory       St = " "$tmp/g2.out" && ok || bad "2 ranks: no gas theory line: $(tail -12 "$tmp/g2.out")"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "flow rates and the gas balance across ranks"
import json, math, sys
t = sys.argv[1]
s = {np: json.load(open(f"{t}/g{np}/summary.json")) for np in (1, 2, 3)}
for np, x in s.items():
    r = x["gas_volume_flux_outlet"] / x["solid_volume_flux_outlet"]
    print(f"{np} rank(s): Q = {x['flow_rate']:.5g} +- {x['flow_rate_stderr']:.2g} kg/s, "
          f"gas/solid volume flux {r:.4f}, bed pressure drop {x['bed_pressure_drop']:.4g} Pa, "
          f"gas share {x['gas_time_fraction']:.2f}")
    assert x["gas"] and x["ranks"] == np
    assert 0.9 < r < 1.1, (np, r)
    assert x["gas_volume_balance_rel"] < 1e-6, (np, x["gas_volume_balance_rel"])
    assert x["particles_initial"] == x["particles_discharged"] + x["particles_remaining"] + x["particles_removed_elsewhere"], x
    assert x["drag_fraction_resolved"] + x["drag_fraction_equilibrium"] + x["drag_fraction_neither"] > 0.999
for np in (2, 3):
    a, b = s[1], s[np]
    d = abs(a["flow_rate"] - b["flow_rate"])
    e = math.hypot(a["flow_rate_stderr"], b["flow_rate_stderr"])
    assert d < 3 * e, (np, d, e)
PY
n_vti=$(ls "$tmp/g3/vtk" 2>/dev/null | grep -c '^gas_.*\.vti$')
[[ $n_vti -ge 2 ]] && grep -q "gas_000001.vti" "$tmp/g3/hopper.pvd" && ok || bad "3 ranks: gas VTK frames ($n_vti)"
"${MPIRUN[@]}" -np 2 "$HF" run "${G[@]}" --out "$tmp/g2b" >/dev/null 2>&1
cmp -s "$tmp/g2/timeseries.csv" "$tmp/g2b/timeseries.csv" && cmp -s "$tmp/g2/final.csv" "$tmp/g2b/final.csv" \
  && cmp -s "$tmp/g2/gas_slice.csv" "$tmp/g2b/gas_slice.csv" && ok || bad "2 ranks twice: the results differ"

# stopped as by SIGINT at a sample of the discharge (test hook), resumed on 2 and on 3 ranks
HF_STOP_AT_SAMPLE=60 "${MPIRUN[@]}" -np 2 -x HF_STOP_AT_SAMPLE "$HF" run "${G[@]}" --out "$tmp/b" >"$tmp/b.out" 2>&1
grep -q "resume with: mpirun -np N hopperflow run .*--restart $tmp/b/checkpoint.chk" "$tmp/b.out" && ok || bad "stop at sample 60: $(tail -3 "$tmp/b.out")"
cp "$tmp/b/checkpoint.chk" "$tmp/b.chk"
"${MPIRUN[@]}" -np 2 "$HF" run "${R[@]}" --restart "$tmp/b/checkpoint.chk" --out "$tmp/b" >"$tmp/b2.out" 2>&1 && ok || bad "resume on 2: $(tail -3 "$tmp/b2.out")"
cmp -s "$tmp/g2/final.csv" "$tmp/b/final.csv" && cmp -s "$tmp/g2/timeseries.csv" "$tmp/b/timeseries.csv" \
  && cmp -s "$tmp/g2/gas_slice.csv" "$tmp/b/gas_slice.csv" && ok || bad "resumed on 2 ranks: not bitwise the run never stopped"
# on another rank count the particles are decomposed afresh and the coupling's state merged
# (each rank's held records handed to the gas, the sums kept once): the run goes on to the end
# with the flow rate of the run never stopped, within three combined errors
cp "$tmp/b.chk" "$tmp/b1.chk"
"${MPIRUN[@]}" -np 3 "$HF" run "${R[@]}" --restart "$tmp/b.chk" --out "$tmp/c" >"$tmp/c.out" 2>&1 && ok || bad "resume on 3: $(tail -3 "$tmp/c.out")"
grep -q "b.chk: written on 2 ranks, resumed on 3: the particles are decomposed afresh" "$tmp/c.out" && ok || bad "resume on 3: no word of the new decomposition"
"$HF" run "${R[@]}" --restart "$tmp/b1.chk" --out "$tmp/c1" >"$tmp/c1.out" 2>&1 && ok || bad "resume on 1: $(tail -3 "$tmp/c1.out")"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "resumed on 3 and on 1 rank"
import json, math, sys
t = sys.argv[1]
a = json.load(open(f"{t}/g2/summary.json"))
for d, np in (("c", 3), ("c1", 1)):
    c = json.load(open(f"{t}/{d}/summary.json"))
    r = c["gas_volume_flux_outlet"] / c["solid_volume_flux_outlet"]
    e = math.hypot(a["flow_rate_stderr"], c["flow_rate_stderr"])
    print(f"resumed on {np}: Q = {c['flow_rate']:.5g} +- {c['flow_rate_stderr']:.2g} (never stopped "
          f"{a['flow_rate']:.5g}), gas/solid volume flux {r:.4f}")
    assert c["ranks"] == np and c["particles_initial"] == a["particles_initial"]
    assert c["particles_initial"] == c["particles_discharged"] + c["particles_remaining"] + c["particles_removed_elsewhere"]
    assert abs(c["flow_rate"] - a["flow_rate"]) < 3 * e, (np, c["flow_rate"], a["flow_rate"], e)
    assert 0.9 < r < 1.1 and c["gas_volume_balance_rel"] < 1e-6, (np, r)
PY
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
