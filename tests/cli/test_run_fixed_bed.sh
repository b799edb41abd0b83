#!/usr/bin/env bash
# `hopperflow run` with [case] type = fixed_bed: gas driven up through a packed bed of fixed
# spheres (d = 2 mm, air) through the coupled voidage, drag and gas code. Pressure drop against
# the drag model's own prediction at the measured voidage, and against Ergun; the packing path.
set -u
HF=${1:?usage: test_run_fixed_bed.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
PY=/usr/bin/python3
common=(--set case.type=fixed_bed --set particles.diameter=2e-3 --set particles.max_overlap=0.01)

# 1. the packing path on a small column (one gas cell across): files, voidage, the target U
"$HF" run "${common[@]}" --set box.lo=0,0,0 --set box.hi=0.0128,0.0128,0.01 \
  --set gas.cell_size=0.0128 --set gas.superficial_velocity=0.0075 --out "$tmp/pack" \
  >"$tmp/pack.log" 2>&1 && ok || bad "packing run failed: $(cat "$tmp/pack.log")"
"$PY" - "$tmp/pack" <<'PY' && ok || bad "packing results"
import csv, json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
for k in ["pressure_drop", "bed_height", "bed_voidage", "superficial_velocity"]:
    assert k in s, k
rows = list(csv.DictReader(open(f"{sys.argv[1]}/bed.csv")))
assert len(rows) == s["particles"] > 100
assert all(float(r["vz"]) == 0.0 for r in rows)
print(f"packing: {len(rows)} spheres, bed {s['bed_height']:.4g} m, voidage {s['bed_voidage']:.4f}")
assert 0.38 < s["bed_voidage"] < 0.6
assert abs(s["superficial_velocity"] / 0.0075 - 1) < 1e-4 and s["pressure_drop"] > 0
PY

# 2. a taller bed made by this case (tests/data/fixed_bed_2mm.csv: 1807 spheres, 2 x 2 cells of
# 3.2 d, made with the command above and box.hi = 0.0128,0.0128,0.077): Re = 1, 10, 30
bed=$HF_SOURCE_DIR/tests/data/fixed_bed_2mm.csv
for U in 0.0075 0.075 0.225; do
  "$HF" run "${common[@]}" --set particles.file="$bed" --set box.lo=0,0,0 \
    --set box.hi=0.0128,0.0128,0.077 --set gas.superficial_velocity=$U --out "$tmp/u$U" \
    >"$tmp/u$U.log" 2>&1 && ok || bad "U = $U failed: $(cat "$tmp/u$U.log")"
done
"$PY" - "$tmp" <<'PY' && ok || bad "fixed bed pressure drops"
import json, sys
for U in ["0.0075", "0.075", "0.225"]:
    s = json.load(open(f"{sys.argv[1]}/u{U}/summary.json"))
    rm, re_ = s["ratio_model"], s["reynolds"]
    me = s["pressure_drop_model"] / s["pressure_drop_ergun"]
    ie = s["interior_dpdz"] / s["interior_dpdz_ergun"]
    print(f"Re {re_:.3g}: voidage {s['bed_voidage']:.4f} (interior {s['interior_voidage']:.4f}), "
          f"dp {s['pressure_drop']:.5g} Pa, / model {rm:.4f}, / Ergun {s['ratio_ergun']:.4f} "
          f"(model/Ergun {me:.4f}); interior -dp/dz / Ergun {ie:.4f}")
    assert abs(s["superficial_velocity"] / float(U) - 1) < 1e-4
    assert 0.38 <= s["interior_voidage"] <= 0.5
    assert abs(rm - 1) < 0.05, rm
    # Ergun: the model itself lies 10-35 % below it (NOTES item 6); the simulation must sit
    # where the model does, and within 25 % of Ergun where the model is (Re ~ 1)
    assert abs(s["ratio_ergun"] - me) < 0.05
    if re_ < 2:
        assert abs(ie - 1) < 0.25, ie
PY
# 3. the other drag laws (gas.drag) on the same bed at Re = 10: the simulated pressure drop is
# each law's own model at the measured voidage (the same 5 % as above); Stokes drag has no
# voidage factor, so it lies far below the Di Felice laws; the gas at rest cannot apply
for law in stokes difelice_paper; do
  "$HF" run "${common[@]}" --set particles.file="$bed" --set box.lo=0,0,0 \
    --set box.hi=0.0128,0.0128,0.077 --set gas.superficial_velocity=0.075 --set gas.drag=$law \
    --out "$tmp/$law" >"$tmp/$law.log" 2>&1 && ok || bad "gas.drag = $law failed: $(cat "$tmp/$law.log")"
done
"$PY" - "$tmp" <<'PY' && ok || bad "fixed bed with the other drag laws"
import json, sys
d = {n: json.load(open(f"{sys.argv[1]}/{n}/summary.json")) for n in ("u0.075", "stokes", "difelice_paper")}
for n, s in d.items():
    print(f"{n}: dp {s['pressure_drop']:.5g} Pa, / its model {s['ratio_model']:.4f}")
    assert abs(s["ratio_model"] - 1) < 0.05, (n, s["ratio_model"])
assert d["stokes"]["pressure_drop"] < 0.5 * d["difelice_paper"]["pressure_drop"] < d["u0.075"]["pressure_drop"]
PY
out=$("$HF" run "${common[@]}" --set gas.solve=no --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "gas.solve = no (--set gas.solve=no) cannot apply to case.type = fixed_bed" <<<"$out" \
  && ok || bad "gas at rest in the fixed bed: rc=$rc $out"
# bad input: gas cells smaller than the spheres
out=$("$HF" run "${common[@]}" --set gas.cell_size=1e-3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "smaller than the spheres" <<<"$out" && ok || bad "small cells: rc=$rc $out"
# a grid beyond the machine's memory: refused at once, before the packing
out=$(timeout 60 "$HF" run "${common[@]}" --set box.lo=0,0,0 --set box.hi=2,2,2 --set gas.cell_size=2e-3 --out "$tmp/x" 2>&1); rc=$?
[[ $rc -eq 2 ]] && grep -q "fixed_bed: .* gas cells of gas.cell_size = 0.002 m and .* particles need about .* GB; this machine has" <<<"$out" && ok || bad "grid beyond memory: rc=$rc $out"
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
