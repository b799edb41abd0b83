#!/usr/bin/env bash
# The hopper in vacuum on several MPI ranks (oversubscribed on two cores), the small soft
# hopper of test_run_hopper.sh (about 1500 particles): the flow rate on 1, 2 and 4 ranks
# within three combined standard errors (independent draws from one bed: two errors would
# fail one comparison in 20 by chance alone, three one in 370; session 11 saw 2.02 errors
# between 1 and 2 ranks, 129.2 +- 4.5 against 116.4 +- 4.5 kg/s, with 4 ranks at 120.4); the particles kept exactly on 4 ranks (initial =
# discharged + remaining + removed elsewhere); the same rank count twice bitwise the same;
# SIGINT and SIGUSR1 under mpirun write one checkpoint (SIGUSR1: status 0); a run stopped at a given sample (as by SIGINT)
# resumed on the same 2 ranks is bitwise the same as the run never stopped, and resumed on 3
# ranks (decomposed afresh) runs to the end.
set -u
HF=${1:?usage: test_mpi_hopper.sh path/to/hopperflow}
tmp=$(mktemp -d); [[ -n ${KEEP:-} ]] || trap 'rm -rf "$tmp"' EXIT; echo "$tmp"
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
small=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
       --set particles.max_overlap=0.01 --threads 1 --set output.plots=no)

"$HF" run "${small[@]}" --out "$tmp/r1" >"$tmp/r1.out" 2>&1 && ok || bad "one rank: $(tail -3 "$tmp/r1.out")"
for np in 2 4; do
  "${MPIRUN[@]}" -np $np "$HF" run "${small[@]}" --out "$tmp/r$np" >"$tmp/r$np.out" 2>&1 && ok || bad "$np ranks: $(tail -3 "$tmp/r$np.out")"
done
grep -q "^flow rate        Q = " "$tmp/r2.out" && ok || bad "2 ranks: no flow rate in the summary: $(cat "$tmp/r2.out")"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "flow rates or bookkeeping across ranks"
import csv, json, math, sys
t = sys.argv[1]
s = {np: json.load(open(f"{t}/r{np}/summary.json")) for np in (1, 2, 4)}
for np, x in s.items():
    rows = list(csv.DictReader(open(f"{t}/r{np}/final.csv")))
    print(f"{np} rank(s): Q = {x['flow_rate']:.4g} +- {x['flow_rate_stderr']:.2g} kg/s, "
          f"rho_b/rho_p = {x['solid_fraction_hemisphere']:.4f}, imbalance {x['imbalance']:.3f}, "
          f"ghosts/rank {x['ghosts_per_rank']:.0f}, communication {x['communication_seconds']:.2g} s")
    assert x["ranks"] == np
    assert x["particles_initial"] == x["particles_discharged"] + x["particles_remaining"] + x["particles_removed_elsewhere"], x
    assert x["particles_remaining"] == len(rows)
    assert x["particles_initial"] == s[1]["particles_initial"]       # the same fill, to round-off
for np in (2, 4):
    a, b = s[1], s[np]
    d = abs(a["flow_rate"] - b["flow_rate"])
    e = math.hypot(a["flow_rate_stderr"], b["flow_rate_stderr"])
    assert d < 3 * e, (np, d, e)
PY
"${MPIRUN[@]}" -np 2 "$HF" run "${small[@]}" --out "$tmp/r2b" >/dev/null 2>&1
cmp -s "$tmp/r2/timeseries.csv" "$tmp/r2b/timeseries.csv" && cmp -s "$tmp/r2/final.csv" "$tmp/r2b/final.csv" \
  && ok || bad "2 ranks twice: the results differ"

# SIGINT to mpirun, forwarded to the ranks, while the default case fills (it fills for a
# minute): one checkpoint and the command that resumes it; SIGUSR1 the same, and mpirun's
# status 0 (after SIGINT Open MPI's mpirun reports 1 whatever the ranks did)
for sig in INT USR1; do
  "${MPIRUN[@]}" -np 2 "$HF" run --threads 1 --set output.plots=no --out "$tmp/s$sig" >"$tmp/s$sig.out" 2>&1 &
  pid=$!
  sleep 4
  kill -$sig $pid; wait $pid; rc=$?
  grep -q "resume with: mpirun -np N hopperflow run .*--restart $tmp/s$sig/checkpoint.chk" "$tmp/s$sig.out" && [[ -s $tmp/s$sig/checkpoint.chk ]] \
    && ok || bad "SIG$sig: $(tail -3 "$tmp/s$sig.out")"
  [[ $sig == INT || $rc -eq 0 ]] && ok || bad "SIG$sig: mpirun's status $rc"
done
# stopped as by SIGINT at a given sample (the test hook HF_STOP_AT_SAMPLE), then resumed
S=("${small[@]}" --set run.duration=0.6 --set output.vtk=no)
"${MPIRUN[@]}" -np 2 "$HF" run "${S[@]}" --out "$tmp/a" >/dev/null 2>&1 && ok || bad "reference run"
HF_STOP_AT_SAMPLE=150 "${MPIRUN[@]}" -np 2 -x HF_STOP_AT_SAMPLE "$HF" run "${S[@]}" --out "$tmp/b" >"$tmp/b.out" 2>&1
grep -q "resume with: mpirun -np N hopperflow run .*--restart $tmp/b/checkpoint.chk" "$tmp/b.out" && ok || bad "stop at sample 150: $(tail -3 "$tmp/b.out")"
cp "$tmp/b/checkpoint.chk" "$tmp/b.chk"
"${MPIRUN[@]}" -np 2 "$HF" run "${S[@]}" --restart "$tmp/b/checkpoint.chk" --out "$tmp/b" >"$tmp/b2.out" 2>&1 && ok || bad "resume on 2: $(tail -3 "$tmp/b2.out")"
cmp -s "$tmp/a/final.csv" "$tmp/b/final.csv" && cmp -s "$tmp/a/timeseries.csv" "$tmp/b/timeseries.csv" \
  && ok || bad "resumed on 2 ranks: not bitwise the run never stopped"
"${MPIRUN[@]}" -np 3 "$HF" run "${S[@]}" --restart "$tmp/b.chk" --out "$tmp/c" >"$tmp/c.out" 2>&1 && ok || bad "resume on 3: $(tail -3 "$tmp/c.out")"
grep -q "b.chk: written on 2 ranks, resumed on 3: the particles are decomposed afresh" "$tmp/c.out" && ok || bad "resume on 3: no word of the new decomposition"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "resumed on 3 ranks"
import json, sys
t = sys.argv[1]
a, c = (json.load(open(f"{t}/{d}/summary.json")) for d in ("a", "c"))
assert c["ranks"] == 3 and c["particles_initial"] == a["particles_initial"]
assert c["particles_initial"] == c["particles_discharged"] + c["particles_remaining"] + c["particles_removed_elsewhere"]
assert abs(c["discharge_time"] - a["discharge_time"]) < 0.01 and c["discharge_time"] > 0.59
PY
# what does not run on several ranks yet says so, with status 2
out=$("${MPIRUN[@]}" -np 2 "$HF" analyse "$tmp/g" 2>&1); rc=$?
grep -q "hopperflow analyse runs on one MPI rank" <<<"$out" && [[ $rc -eq 2 ]] && ok || bad "analyse on 2 ranks: rc=$rc $out"
# (the sweep runs under mpirun: its groups, test_mpi_sweep.sh; the hopper in gas on several
# ranks: test_mpi_hopper_gas.sh; the other gas cases: test_mpi_gas_cases.sh)
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
