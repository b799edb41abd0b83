#!/usr/bin/env bash
# The fuzz corpus' malformed inputs (tests/fuzz/*/bad-*, crash-*) through the program itself:
# every one is refused with exit status 2 and a message that names the file. Configurations
# (`hopperflow run FILE`), particle files (a box case whose particles.file is the input),
# timeseries.csv (`hopperflow analyse`), beds (`run --bed`) and checkpoints (`run --restart`,
# each as it is and with its checksum made right, as the fuzz targets read them). Inputs in
# the fuzz targets' own format (INI text, then NUL-separated command-line words; a
# timeseries, then NUL and a summary.json) are split the same way here.
set -u
HF=${1:?usage: test_fuzz_corpus.sh path/to/hopperflow}
SRC=${HF_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
C=$SRC/tests/fuzz
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
# expect2 WHAT NAME CMD...: status 2 and NAME in the message
expect2() {
  local what=$1 name=$2; shift 2
  local out rc
  out=$(timeout 60 "$@" 2>&1 >/dev/null); rc=$?
  if [[ $rc -eq 2 ]] && grep -qF -- "$name" <<<"$out"; then passes=$((passes + 1))
  else echo "FAIL: $what: status $rc, message: $(head -c 300 <<<"$out")"; fails=$((fails + 1)); fi
}
# split FILE OUT1 OUT2: the bytes before the first NUL into OUT1, those after into OUT2
split() {
  /usr/bin/python3 - "$@" <<'PY'
import sys
d = open(sys.argv[1], 'rb').read()
a, _, b = d.partition(b'\0')
open(sys.argv[2], 'wb').write(a)
open(sys.argv[3], 'wb').write(b)
PY
}
fixsum() {
  /usr/bin/python3 - "$@" <<'PY'
import struct, sys
d = open(sys.argv[1], 'rb').read()
if len(d) >= 32:
    h = 0xcbf29ce484222325
    for x in d[:-8]:
        h = ((h ^ x) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    d = d[:-8] + struct.pack('<Q', h)
open(sys.argv[2], 'wb').write(d)
PY
}
for f in "$C"/config/bad-* "$C"/config/crash-*; do
  [[ -e $f ]] || continue
  split "$f" "$tmp/case.ini" "$tmp/words"
  mapfile -d '' words < <(cat "$tmp/words")
  expect2 "config $(basename "$f")" "" "$HF" config "$tmp/case.ini" "${words[@]}"
  grep -q . "$tmp/words" || expect2 "run $(basename "$f")" "$tmp/case.ini" "$HF" run "$tmp/case.ini" --out "$tmp/o"
done
for f in "$C"/csv/bad-* "$C"/csv/crash-*; do
  [[ -e $f ]] || continue
  cp "$f" "$tmp/particles.csv"
  printf '[case]\ntype = box\n[particles]\nfile = particles.csv\n[run]\nduration = 0.01\n[output]\nvtk = no\nplots = no\n' >"$tmp/box.ini"
  expect2 "csv $(basename "$f")" "$tmp/particles.csv" "$HF" run "$tmp/box.ini" --out "$tmp/o"
done
mkdir -p "$tmp/run"
for f in "$C"/analyse/bad-* "$C"/analyse/crash-*; do
  [[ -e $f ]] || continue
  split "$f" "$tmp/run/timeseries.csv" "$tmp/run/summary.json"
  [[ -s $tmp/run/summary.json ]] ||
    printf '{\n  "particle_diameter": 0.1,\n  "particle_density": 2700,\n  "min_bed_height": 0.1\n}\n' >"$tmp/run/summary.json"
  expect2 "analyse $(basename "$f")" "$tmp/run/" "$HF" analyse "$tmp/run"
done
S=(run "$C/hopper.ini" --threads 1 --out "$tmp/o")
for kind in bed checkpoint; do
  opt=--bed; [[ $kind == checkpoint ]] && opt=--restart
  for f in "$C"/$kind/bad-* "$C"/$kind/crash-*; do
    [[ -e $f ]] || continue
    gas=(); grep -q 'hgas\.' "$f" && gas=(--set gas.enabled=yes)
    cp "$f" "$tmp/in.chk"
    expect2 "$kind $(basename "$f")" "$tmp/in.chk" "$HF" "${S[@]}" "${gas[@]}" $opt "$tmp/in.chk"
    fixsum "$f" "$tmp/fixed.chk"
    expect2 "$kind $(basename "$f") (checksum made right)" "$tmp/fixed.chk" "$HF" "${S[@]}" "${gas[@]}" $opt "$tmp/fixed.chk"
  done
done
# a printed configuration reads back, also with a long --set in its comments (fuzz_config's
# round trip; the comment had taken the line past the INI reader's 199 characters)
long="hopper.diameter=4.$(printf '0%.0s' {1..130})5"
if "$HF" config --set "$long" >"$tmp/printed.ini" 2>"$tmp/err" && "$HF" config "$tmp/printed.ini" >/dev/null 2>"$tmp/err"; then
  passes=$((passes + 1))
else echo "FAIL: the printed configuration does not read back: $(head -c 300 "$tmp/err")"; fails=$((fails + 1)); fi
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
