#!/usr/bin/env bash
# Killed anywhere (issue 18): a small hopper killed with SIGKILL at random moments, at least 20
# times, some of them while a checkpoint is being written (the hook HF_TEST_SLOW_WRITE slows
# the write so that the window is hit on purpose), resumed each time from the checkpoint on
# disk (or started afresh when none was written yet), ends with final.csv and timeseries.csv
# bitwise equal to those of a run never stopped (same thread count); in vacuum from the start,
# and with gas from a settled bed; and the tiny sweep killed between and during its runs.
set -u
HF=${1:?usage: test_kill_anywhere.sh path/to/hopperflow}
tmp=$(mktemp -d); [[ -n ${KEEP:-} ]] || trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
export OMP_NUM_THREADS=1
# (run.dt_fraction = 0.02, t_c/50: the work of a run long enough for 20 random kills of 0.1
# to 1 s each; at the default t_c/20 the run ended after 18)
S=(--set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75
   --set particles.max_overlap=0.01 --threads 1 --set run.duration=1.2 --set output.vtk=no
   --set output.plots=no --set output.checkpoint_interval=0.3 --set run.dt_fraction=0.02)
# killed NAME FIRST... : run the case of S (plus FIRST... on the first start) into $tmp/NAME,
# killing it 20 times at random moments and resuming it from its checkpoint, to the end; then
# compare with $tmp/NAME.ref
killed() {
  local name=$1; shift
  local d=$tmp/$name kills=0 in_write=0 runs=0 done=0 pid rc
  mkdir -p "$d"
  while ((runs < 200)); do
    runs=$((runs + 1))
    local args=("${S[@]}" --out "$d")
    if [[ -s $d/checkpoint.chk ]]; then args+=(--restart "$d/checkpoint.chk"); else args+=("$@"); fi
    HF_TEST_SLOW_WRITE=15000 "$HF" run "${args[@]}" >"$d/log" 2>&1 &   # 15 ms a 64 KB chunk
    pid=$!
    if ((kills < 20)); then
      sleep "0.$((RANDOM % 9 + 1))$((RANDOM % 10))"
      if kill -KILL $pid 2>/dev/null; then
        wait $pid 2>/dev/null
        kills=$((kills + 1))
        # a temporary file left behind: the kill came while a checkpoint was being written
        if compgen -G "$d/checkpoint.chk.tmp.*" >/dev/null; then
          in_write=$((in_write + 1))
          rm -f "$d"/checkpoint.chk.tmp.*
        fi
        continue
      fi
    fi
    wait $pid; rc=$?
    [[ $rc -eq 0 ]] && { done=1; break; }
    bad "$name: run $runs ended with status $rc: $(tail -3 "$d/log")"; break
  done
  echo "$name: killed $kills times ($in_write while writing a checkpoint) in $runs runs"
  ((kills >= 20)) && ok || bad "$name: only $kills kills before it ended"
  ((in_write >= 1)) && ok || bad "$name: no kill landed while a checkpoint was written"
  ((done)) && ok || bad "$name: the run never finished"
  cmp -s "$tmp/$name.ref/final.csv" "$d/final.csv" && cmp -s "$tmp/$name.ref/timeseries.csv" "$d/timeseries.csv" \
    && ok || bad "$name: the run killed $kills times differs from the one never stopped"
}
RANDOM=17
# in vacuum, from the start (killed while filling and while discharging)
"$HF" run "${S[@]}" --out "$tmp/vacuum.ref" >/dev/null 2>&1 && ok || bad "reference run"
killed vacuum
# with gas, from a settled bed (the resettling and the coupled discharge killed)
"$HF" run "${S[@]}" --fill-only --out "$tmp/bed" >/dev/null 2>&1 && ok || bad "the bed"
S=("${S[@]}" --scale 1e-3 --set gas.enabled=yes --set run.duration=0.08)
"$HF" run "${S[@]}" --bed "$tmp/bed/bed.chk" --out "$tmp/gas.ref" >/dev/null 2>&1 && ok || bad "gas reference run"
killed gas --bed "$tmp/bed/bed.chk"
# the tiny sweep killed (SIGKILL) between and during its runs, rerun each time: its runs are
# stopped with the sweep (they checkpoint and resume), and sweep.csv ends as that of a sweep
# never stopped (but for the wall times)
SW=(sweep --preset tiny --gas both --jobs 1 --threads 1)
"$HF" "${SW[@]}" --out "$tmp/sweep.ref" >/dev/null 2>&1 && ok || bad "reference sweep"
sk=0 srun=0
while ((srun < 60)); do
  srun=$((srun + 1))
  HF_TEST_SLOW_WRITE=15000 "$HF" "${SW[@]}" --out "$tmp/sweep" >"$tmp/sweep.log" 2>&1 &
  pid=$!
  if ((sk < 8)); then
    sleep "$((RANDOM % 3)).$((RANDOM % 10))"
    if kill -KILL $pid 2>/dev/null; then
      wait $pid 2>/dev/null; sk=$((sk + 1))
      sleep 0.5   # its runs stop on SIGTERM, writing their checkpoints
      continue
    fi
  fi
  wait $pid && break
  bad "sweep run $srun: $(tail -3 "$tmp/sweep.log")"; break
done
pgrep -f "$tmp/sweep/" >/dev/null && bad "a run of the killed sweep is still running" || ok
echo "sweep: killed $sk times in $srun starts"
((sk >= 8)) && ok || bad "sweep: only $sk kills"
cmp -s <(cut -d, -f1-10 "$tmp/sweep.ref/sweep.csv") <(cut -d, -f1-10 "$tmp/sweep/sweep.csv") \
  && ok || bad "the killed sweep's sweep.csv differs: $(diff <(cut -d, -f1-10 "$tmp/sweep.ref/sweep.csv") <(cut -d, -f1-10 "$tmp/sweep/sweep.csv"))"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
