#!/usr/bin/env bash
# Blow-ups caught (issue 18): a state gone wrong stops the run at once with exit status 1, a
# message naming the step, the time, the particle id and position, the quantity and the
# likely cause, and the state written for inspection; each cause driven on purpose: a time
# step about the contact time, a stiffness far too low for the load (a lattice dropped 2 d
# onto the floor), a speed limit, a
# particle through a wall (refused as input), a NaN in a particle file (refused as input),
# and the hopper's fill with a stiffness far too low.
set -u
HF=${1:?usage: test_blowup.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
/usr/bin/python3 - "$tmp/p.csv" <<'PY'
import sys
d = 1e-3
with open(sys.argv[1], "w") as f:
    f.write("x,y,z,vx,vy,vz,wx,wy,wz,diameter,density\n")
    for k in range(8):
        for j in range(6):
            for i in range(6):
                f.write(",".join("%.17g" % a for a in [(i + 0.5) * d, (j + 0.5) * d, (k + 2.5) * d,
                                                      0, 0, 0, 0, 0, 0, d, 2500]) + "\n")
PY
cat > "$tmp/box.ini" <<'INI'
[case]
type = box
[particles]
file = p.csv
stiffness = 2000
[box]
lo = 0 0 0
hi = 0.006 0.006 0.02
walls = xlo xhi ylo yhi zlo
[run]
duration = 0.06
INI
expect() { # name rc pattern... : the run's status and every pattern in its messages
  local name=$1 want=$2; shift 2
  [[ $rc -eq $want ]] || { bad "$name: status $rc, wanted $want: $out"; return; }
  for pat in "$@"; do grep -q -- "$pat" <<<"$out" || { bad "$name: no '$pat' in: $out"; return; }; done
  ok
}
out=$("$HF" run "$tmp/box.ini" --set run.dt=5e-5 --out "$tmp/dt" 2>&1); rc=$?
expect "dt about t_c" 1 "blow-up at step [0-9]* (t = " "particle id [0-9]* at (" "overlaps particle id" \
  "above run.overlap_limit" "likely cause: the time step is too large against the contact time"
[[ -s $tmp/dt/checkpoint.csv ]] && ok || bad "dt: no state written"
out=$("$HF" run "$tmp/box.ini" --set particles.stiffness=2 --out "$tmp/k" 2>&1); rc=$?
expect "stiffness far too low" 1 "blow-up at step" "likely cause: the stiffness is too low for the load"
out=$("$HF" run "$tmp/box.ini" --set run.speed_limit=0.05 --out "$tmp/v" 2>&1); rc=$?
expect "speed limit" 1 "blow-up at step" "moves at 0.05[0-9]* m/s, above run.speed_limit = 0.05 m/s"
# the same box with its defaults runs through
"$HF" run "$tmp/box.ini" --out "$tmp/good" >/dev/null 2>&1 && ok || bad "the box with its defaults failed"
# a particle through a solid face (input): refused
sed '2s/^[^,]*/-0.01/' "$tmp/p.csv" > "$tmp/out.csv"
out=$("$HF" run "$tmp/box.ini" --set particles.file="$tmp/out.csv" --out "$tmp/o" 2>&1); rc=$?
expect "beyond a solid face" 2 "particle id 0 lies 0.01 m beyond the solid face xlo"
# a NaN in the particle file: refused with the file and line
sed '3s/^\([^,]*\),\([^,]*\),[^,]*/\1,\2,nan/' "$tmp/p.csv" > "$tmp/nan.csv"
out=$("$HF" run "$tmp/box.ini" --set particles.file="$tmp/nan.csv" --out "$tmp/n" 2>&1); rc=$?
expect "NaN in the file" 2 "nan.csv:3: column 3 = 'nan' is not a finite number"
# the hopper: a fill time step far too large; the state written
out=$("$HF" run --set hopper.outlet_diameter=0.375 --set hopper.diameter=0.75 --set hopper.fill_height=0.75 \
  --set particles.stiffness=20 --threads 1 --out "$tmp/h" 2>&1); rc=$?
expect "hopper fill" 1 "blow-up at step" "likely cause: the stiffness is too low for the load" "the state at the stop is in $tmp/h/blowup.csv"
[[ $(wc -l < "$tmp/h/blowup.csv") -gt 100 ]] && ok || bad "hopper: blowup.csv"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
