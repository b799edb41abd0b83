#!/usr/bin/env bash
# `hopperflow run` with [case] type = fluidised_bed and fluidised_bed.column = cylinder, about
# 70 s. (1) A round column of 0.5 mm sand in air, 8 gas cells across, 4 cells of packed bed
# (about 7300 particles), at U = 0.3 m/s (below minimum fluidisation), its gas walls slipping
# along the axis (the default): the DEM cylinder has the area of the gas's fluid cells
# (summary.json's column_area = pi D^2 / 4, D within the box, a whole number of cells), every
# particle lies inside it (bed.vtp, to the contact's overlap), the gas leaves through the top
# at the inflow's U (the inflow over the fluid cells, the gas volume balance), and the
# column's momentum balances: the pressure drop and the floor's load carry the bed's buoyant
# weight (computed here from the particles, the densities and the area) to 0.5 % (measured
# 0.9998; on 6 cells across 0.986: the staircase's rim, docs/coupling.md). (2) No-slip gas
# walls (0.1 mm sand, 6 cells across, 2 high, 0.01 m/s): walls that take momentum from the
# gas can never leave the particles less than their weight. Then bad input: exit 2.
set -u
HF=${1:?usage: test_run_fluidised_column.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
PY=/usr/bin/python3
source "$(dirname "$0")/small_fluidised_bed.sh"
sand=("${fluidised_bed_base[@]}" --set particles.diameter=5e-4 --set fluidised_bed.column=cylinder
      --set box.lo=0,0,0 --set box.hi=0.0128,0.0128,0.0064 --set gas.superficial_velocity=0.3
      --set fluidised_bed.stage_time=0.05)
sticky=("${fluidised_bed_base[@]}" --set fluidised_bed.column=cylinder --set box.lo=0,0,0
        --set box.hi=0.00192,0.00192,0.00064 --set gas.superficial_velocity=0.01
        --set fluidised_bed.stage_time=0.05 --set fluidised_bed.gas_walls=wall)

# 1. the round column, slip along its axis; 2. with no-slip gas walls
"$HF" run "${sand[@]}" --out "$tmp/c" >"$tmp/c.log" 2>&1 \
  && ok || bad "round column run failed: $(tail -5 "$tmp/c.log")"
"$HF" run "${sticky[@]}" --out "$tmp/w" >"$tmp/w.log" 2>&1 \
  && ok || bad "no-slip round column run failed: $(tail -5 "$tmp/w.log")"
"$PY" - "$tmp/c" "$tmp/w" <<'PY' && ok || bad "round column"
import json, math, re, struct, sys
def column(d, cells, box, walls):
    s = json.load(open(f"{d}/summary.json"))
    assert s["column"] == "cylinder" and s["gas_walls"] == walls, (s["column"], s["gas_walls"])
    D, A = s["column_diameter"], s["column_area"]
    assert abs(math.pi * D * D / 4 / A - 1) < 1e-12, (D, A)
    assert 0.9 * box < D <= box * (1 + 1e-12), D
    h = s["column_width"] / cells     # the fluid cells' area: a whole number of cells
    assert abs(A / (h * h) - round(A / (h * h))) < 1e-9, A / (h * h)
    raw = open(f"{d}/bed.vtp", "rb").read()
    base = raw.index(b'<AppendedData encoding="raw">') + len(b'<AppendedData encoding="raw">')
    base = raw.index(b"_", base) + 1
    def array(pattern):
        off = int(re.search(pattern, raw).group(1))
        nb = struct.unpack_from("<Q", raw, base + off)[0]
        return struct.unpack_from(f"<{nb // 8}d", raw, base + off + 8)
    dia = array(rb'Name="diameter"[^>]*offset="(\d+)"')
    x = array(rb'<Points>\s*<DataArray[^>]*offset="(\d+)"')
    n = len(dia)
    assert n == s["particles"], (n, s["particles"])
    c = box / 2
    worst = max(math.hypot(x[3 * i] - c, x[3 * i + 1] - c) + dia[i] / 2 - D / 2 for i in range(n))
    assert worst < 0.03 * s["particle_diameter"], worst    # max_overlap 2 %
    assert abs(s["superficial_velocity"] / s["superficial_velocity_target"] - 1) < 1e-6
    W = (s["particle_density"] - s["gas_density"]) * s["gravity"] * sum(math.pi / 6 * q**3 for q in dia) / A
    assert abs(W / s["bed_weight_per_area"] - 1) < 1e-12
    b = (s["pressure_drop"] + s["floor_load_per_area"]) / W
    print(f"round column ({walls}): D {D:.5g} m, {n} particles, worst reach past the wall "
          f"{worst:.3g} m, dp / W {s['pressure_drop'] / W:.4f}, (dp + floor) / W {b:.5f}")
    return b
b = column(sys.argv[1], 8, 0.0128, "slip")
assert abs(b - 1) < 0.005, b
b = column(sys.argv[2], 6, 0.00192, "wall")
assert b > 1, b
PY

# 2. bad input
expect2() {  # name, grep pattern, args...
  local name=$1 pat=$2; shift 2
  out=$("$HF" run "${fluidised_bed_base[@]}" "$@" --out "$tmp/x" 2>&1); rc=$?
  [[ $rc -eq 2 ]] && grep -q -- "$pat" <<<"$out" && ok || bad "$name: rc=$rc $out"
}
expect2 "oval box" "box.hi - box.lo = 0.00192 x 0.00128 m across .*: fluidised_bed.column = cylinder (--set fluidised_bed.column=cylinder) takes its diameter from the x width" \
  --set fluidised_bed.column=cylinder --set box.lo=0,0,0 --set box.hi=0.00192,0.00128,0.00064
expect2 "column kind" "fluidised_bed.column = 'round'" --set fluidised_bed.column=round
expect2 "narrow round" "a round column 0.00032 m across (1 gas cells) has no room" \
  --set fluidised_bed.column=cylinder --set box.lo=0,0,0 --set box.hi=0.00032,0.00032,0.00064
echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
