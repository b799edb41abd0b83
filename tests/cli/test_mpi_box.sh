#!/usr/bin/env bash
# The box case on 1, 2, 3 and 4 MPI ranks (oversubscribed on two cores): a dense box of
# 5760 polydisperse, spinning spheres with friction and rolling friction settles 200 steps;
# every rank count (and 2 threads on 1 and 2 ranks) gives the one-rank positions to 1e-9 d
# and kinetic energy to 1e-9 (the sums differ only in order), the same rank count twice gives bitwise the same final.csv,
# and with the floor open (particles falling out) the count is conserved exactly on 4 ranks.
set -u
HF=${1:?usage: test_mpi_box.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive

/usr/bin/python3 - "$tmp/p.csv" <<'PY'
import random, sys
random.seed(3)
d = 1e-3
with open(sys.argv[1], "w") as f:
    f.write("x,y,z,vx,vy,vz,wx,wy,wz,diameter,density\n")
    for k in range(40):
        for j in range(12):
            for i in range(12):
                x = [(i + 0.5) * d * 0.999 + (2e-4 * d if k % 2 else 0), (j + 0.5) * d * 0.999,
                     (k + 0.5) * d * 0.999]
                v = [random.uniform(-0.05, 0.05) for _ in range(3)]
                w = [random.uniform(-50, 50) for _ in range(3)]
                f.write(",".join("%.17g" % a for a in x + v + w + [d * random.uniform(0.95, 1.05), 2500]) + "\n")
PY
cat > "$tmp/box.ini" <<'INI'
[case]
type = box
[particles]
file = p.csv
friction = 0.5
restitution = 0.5
rolling_friction = 0.05
stiffness = 2000
[walls]
friction = 0.3
[box]
lo = 0 0 0
hi = 0.012 0.012 0.05
walls = xlo xhi ylo yhi zlo
[run]
dt = 1e-6
duration = 2e-4
overlap_limit = 0.2       ; the lattice's polydisperse neighbours start 5 % into each other
INI
"$HF" run "$tmp/box.ini" --threads 1 --out "$tmp/r1" 2>"$tmp/err" && ok || bad "one rank: $(cat "$tmp/err")"
for np in 2 3 4; do
  "${MPIRUN[@]}" -np $np "$HF" run "$tmp/box.ini" --threads 1 --out "$tmp/r$np" >"$tmp/err" 2>&1 && ok || bad "$np ranks: $(cat "$tmp/err")"
done
"${MPIRUN[@]}" -np 3 "$HF" run "$tmp/box.ini" --threads 1 --out "$tmp/r3b" >/dev/null 2>&1
# two threads a rank: the threaded force loop with ghosts (2880 particles a rank on 2 ranks,
# above HF_DEM_OMP_MIN = 2048)
"$HF" run "$tmp/box.ini" --threads 2 --out "$tmp/r1t2" >/dev/null 2>&1
"${MPIRUN[@]}" -np 2 "$HF" run "$tmp/box.ini" --threads 2 --out "$tmp/r2t2" >/dev/null 2>&1
cmp -s "$tmp/r3/final.csv" "$tmp/r3b/final.csv" && ok || bad "3 ranks twice: final.csv differs"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "ranks against one rank"
import csv, json, sys
t = sys.argv[1]
def load(d):
    return {int(r["id"]): r for r in csv.DictReader(open(f"{t}/{d}/final.csv"))}, json.load(open(f"{t}/{d}/summary.json"))
a, sa = load("r1")
assert sa["steps"] == 200 and sa["ranks"] == 1, sa
for np in (2, 3, 4, "1t2", "2t2"):
    b, sb = load(f"r{np}")
    assert b.keys() == a.keys(), np
    dx = max(abs(float(a[i][k]) - float(b[i][k])) for i in a for k in "xyz") / 1e-3
    ke = abs(sb["kinetic_energy"] - sa["kinetic_energy"]) / sa["kinetic_energy"]
    print(f"{np} ranks: largest position difference {dx:.3g} d, kinetic energy {ke:.3g}, "
          f"imbalance {sb['imbalance']:.3f}, ghosts/rank {sb['ghosts_per_rank']:.0f}, migrated {sb['migrated']}")
    assert sb["ranks"] == int(str(np)[0]) and sb["neighbour_builds"] == sa["neighbour_builds"], sb
    assert dx < 1e-9 and ke < 1e-9, (np, dx, ke)
    assert sb["migrated"] > 0 or sb["ranks"] == 1
PY
# the floor open: particles fall out; the count is kept exactly
sed -e 's/^walls = .*/walls = xlo xhi ylo yhi/' -e 's/^lo = .*/lo = 0 0 0.006/' -e 's/^duration = .*/duration = 3e-3/' "$tmp/box.ini" > "$tmp/fall.ini"
"$HF" run "$tmp/fall.ini" --threads 1 --out "$tmp/f1" >/dev/null 2>&1
"${MPIRUN[@]}" -np 4 "$HF" run "$tmp/fall.ini" --threads 1 --out "$tmp/f4" >"$tmp/err" 2>&1 && ok || bad "falling on 4 ranks: $(cat "$tmp/err")"
/usr/bin/python3 - "$tmp" <<'PY' && ok || bad "count on 4 ranks"
import csv, json, sys
t = sys.argv[1]
s1, s4 = (json.load(open(f"{t}/{d}/summary.json")) for d in ("f1", "f4"))
rows = list(csv.DictReader(open(f"{t}/f4/final.csv")))
print(f"falling: {s4['particles_out']} out, {len(rows)} left of {s4['particles_in']} on 4 ranks "
      f"({s1['particles_out']} out on one)")
assert s4["particles_in"] == 5760 == s4["particles_out"] + len(rows) == s4["particles_out"] + s4["particles_left"]
assert s4["particles_out"] == s1["particles_out"] > 100
PY
# a blow-up on one rank stops every rank (no rank left waiting), status 1, the particle named
out=$(timeout 120 "${MPIRUN[@]}" -np 3 "$HF" run "$tmp/box.ini" --threads 1 --set run.dt=5e-5 --set run.overlap_limit=0.06 --out "$tmp/bu" 2>&1); rc=$?
[[ $rc -eq 1 ]] && grep -q "blow-up at step .*particle id [0-9]* at (" <<<"$out" && ok || bad "blow-up on 3 ranks: rc=$rc $(tail -5 <<<"$out")"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
