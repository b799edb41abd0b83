#!/usr/bin/env bash
# Replay the fuzz corpus and fuzz the readers of outside data (tests/fuzz/fuzz_*.c).
#
#   tests/fuzz/run.sh [--build DIR] [--seconds N] [--replay-only] [TARGET...]
#
# --build DIR     the HF_FUZZ=ON build folder (default build-fuzz; make fuzz configures it)
# --seconds N     fuzz each target N seconds after the replay (default 30)
# --replay-only   run every file of the corpus tests/fuzz/TARGET/ once, no fuzzing
# --known REGEX   findings whose first frame in the project is in a file matching REGEX are
#                 reported as known and open (not a failure), the fuzzing restarted for the
#                 time left, at most 3 times (default '': none; the findings once open in
#                 src/dem and src/cases are fixed and in the corpus as crash-*)
# TARGET          config checkpoint bed csv analyse (default: all)
#
# The replay runs each corpus file once under AddressSanitizer, UndefinedBehaviorSanitizer
# and LeakSanitizer. The fuzzing starts from the corpus and keeps what it finds new in
# DIR/fuzz/corpus/TARGET (not in the source tree); a crash, a hang (-timeout), a leak or an
# allocation over -malloc_limit_mb writes its input to DIR/fuzz/artifacts/ and fails the run:
# fix the reader, then copy the input into tests/fuzz/TARGET/ as a regression. Each target's
# executions go to DIR/fuzz/TARGET.log (the "Done N runs" line) and to a summary at the end.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=build-fuzz seconds=30 replay_only=0 targets=() known=''
while (($#)); do
  case $1 in
    --build) build=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --replay-only) replay_only=1; shift ;;
    --known) known=$2; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    -*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
((${#targets[@]})) || targets=(config checkpoint bed csv analyse)
build=$(cd "$build" && pwd) || { echo "run.sh: no build folder $build (make fuzz)" >&2; exit 2; }
work="$build/fuzz"
mkdir -p "$work/artifacts"
# the dictionary follows the key table
if ! "$here/make_dict.sh" "$work/config.dict" || ! cmp -s "$work/config.dict" "$here/config.dict"; then
  echo "run.sh: tests/fuzz/config.dict is not the key table's: run tests/fuzz/make_dict.sh" >&2
  exit 1
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# -malloc_limit_mb: no reader needs a tenth of that for the corpus' files (a few 100 kB)
common=(-timeout=10 -malloc_limit_mb=1024 -rss_limit_mb=2048)
fails=0 summary=()
for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/fuzz_$t"
  seeds="$here/$t"
  [[ -x $exe && -d $seeds ]] || { echo "run.sh: $t: no $exe or $seeds" >&2; fails=$((fails + 1)); continue; }
  dict=(); [[ $t == config ]] && dict=(-dict="$here/config.dict")
  files=("$seeds"/*)
  if ! nice -n 10 "$exe" "${common[@]}" "${files[@]}" >"$work/$t.replay.log" 2>&1; then
    echo "run.sh: $t: replaying the corpus failed:"; tail -40 "$work/$t.replay.log"
    fails=$((fails + 1)); summary+=("$t: corpus replay FAILED"); continue
  fi
  summary+=("$t: ${#files[@]} corpus files replayed")
  ((replay_only)) && continue
  mkdir -p "$work/corpus/$t"
  t0=$SECONDS runs=0 known_found=() rc=0
  for attempt in 1 2 3 4; do
    left=$((seconds - (SECONDS - t0)))
    ((left > 0)) || break
    nice -n 10 "$exe" "${common[@]}" "${dict[@]}" -max_total_time="$left" -close_fd_mask=3 \
      -print_final_stats=1 -artifact_prefix="$work/artifacts/$t-" "$work/corpus/$t" "$seeds" \
      >"$work/$t.log" 2>&1
    rc=$?
    n=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$work/$t.log" | grep -oE '[0-9]+$' || true)
    [[ -z $n ]] && n=$(grep -oE '^#[0-9]+' "$work/$t.log" | tail -1 | tr -d '#')
    runs=$((runs + ${n:-0}))
    ((rc)) || break
    cat "$work/$t.log" >>"$work/$t.all.log"
    # the first frame in the project's own sources (src/, app/) of the report
    where=$(grep -oE '#[0-9]+ 0x[0-9a-f]+ in [^ ]+ [^ ]*/(src|app)/[^:]+' "$work/$t.log" | head -1 |
            grep -oE '(src|app)/[^:]+$' || true)
    if [[ -n $known && -n $where && $where =~ $known ]]; then
      art=$(grep -oE 'Test unit written to [^ ]+' "$work/$t.log" | tail -1 | sed 's/.* to //')
      known_found+=("$where (${art:-no artifact})")
      rc=0
      continue
    fi
    break
  done
  for k in "${known_found[@]}"; do summary+=("$t: known open finding in $k"); done
  if ((rc)); then
    echo "run.sh: $t: the fuzzer found a problem (status $rc):"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written|fuzz_[a-z]+:' "$work/$t.log" | head -20
    fails=$((fails + 1)); summary+=("$t: FAILED after $runs executions, see $work/$t.log")
  else
    found="nothing found"; ((${#known_found[@]})) && found="${#known_found[@]} known open finding(s), nothing new"
    summary+=("$t: $runs executions in $((SECONDS - t0)) s, corpus $(ls "$work/corpus/$t" | wc -l) files, $found")
  fi
done
printf 'run.sh: %s\n' "${summary[@]}"
exit $((fails > 0))
