#!/usr/bin/env bash
# CLI tests of `hopperflow theory` and `hopperflow config`: exit codes, error messages that name
# file:line, key, value and range, JSON/CSV output that other tools can read.
set -u
HF=${1:?usage: test_theory_cli.sh path/to/hopperflow}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok()   { passes=$((passes + 1)); }
bad()  { echo "FAIL: $*"; fails=$((fails + 1)); }

# expect STATUS PATTERN -- command...: exit status and a regex that stderr+stdout must match
expect() {
  local want=$1 pat=$2; shift 3
  local out; out=$("$@" 2>&1); local rc=$?
  if [[ $rc -ne $want ]]; then bad "exit $rc (want $want): $*"; echo "$out" | head -5; return; fi
  if [[ -n $pat ]] && ! grep -Eq -- "$pat" <<<"$out"; then bad "no /$pat/ in output of: $*"; echo "$out" | head -5; return; fi
  ok
}

expect 0 "Beverloo, Eq. \(14\)" -- "$HF" theory
expect 0 "Beverloo, Eq. \(14\)" -- "$HF"
expect 0 "^hopperflow [0-9]+\.[0-9]+" -- "$HF" --version
expect 0 "usage: hopperflow COMMAND" -- "$HF" --help
expect 0 "--table1" -- "$HF" theory --help
expect 0 "usage: hopperflow config" -- "$HF" config --help
expect 2 "unknown command 'nosuch'" -- "$HF" nosuch
expect 2 "unknown option '--bogus'" -- "$HF" theory --bogus

# configuration errors: file:line, key, value, allowed range, nearest key
cat > "$tmp/typo.ini" <<'INI'
[hopper]
outlet_diameter = 1.0
diamter = 3.0
INI
expect 2 "typo.ini:3: unknown key 'diamter' in section \[hopper\].*did you mean hopper.diameter" -- "$HF" theory "$tmp/typo.ini"
printf '[hoper]\ndiameter = 3\n' > "$tmp/sect.ini"
expect 2 "sect.ini:2: unknown section \[hoper\].*did you mean hopper.diameter" -- "$HF" theory "$tmp/sect.ini"
printf '[particles]\n; comment\ndiameter = 6.25mm\n' > "$tmp/num.ini"
expect 2 "num.ini:3: particles.diameter = '6.25mm' is not a number \(expected a real number in \(0, inf\) m\)" -- "$HF" theory "$tmp/num.ini"
printf '[gas]\nviscosity = -1e-5\n' > "$tmp/neg.ini"
expect 2 "neg.ini:2: gas.viscosity = -1e-5 is out of range: allowed \(0, inf\) Pa s" -- "$HF" theory "$tmp/neg.ini"
printf '[theory]\nvoidage = 1.2\n' > "$tmp/void.ini"
expect 2 "void.ini:2: theory.voidage = 1.2 is out of range: allowed \(0, 1\)" -- "$HF" theory "$tmp/void.ini"
printf '[hopper]\noutlet_diameter = 0.09\n' > "$tmp/db.ini"
expect 2 "hopper.outlet_diameter = 0.09 m \(.*db.ini:2\) must exceed hopper.beverloo_k \* particles.diameter" -- "$HF" theory "$tmp/db.ini"
printf '[hopper]\nthis is not ini\n' > "$tmp/junk.ini"
expect 2 "junk.ini:2: malformed line" -- "$HF" theory "$tmp/junk.ini"
expect 2 "cannot open the configuration file" -- "$HF" theory "$tmp/missing.ini"
expect 2 "--set particles.density=0: particles.density = 0 is out of range" -- "$HF" theory --set particles.density=0
expect 2 "expected section.key=value" -- "$HF" theory --set density=3
expect 2 "--scale run.scale=-1: run.scale = -1 is out of range" -- "$HF" theory --scale -1
# every error of a file at once
printf '[gas]\nviscosity = x\ndensity = y\n' > "$tmp/two.ini"
out=$("$HF" theory "$tmp/two.ini" 2>&1); [[ $(grep -c '^error:' <<<"$out") -eq 2 ]] && ok || bad "two errors not both reported: $out"

# warnings do not stop the run
expect 0 "warning: hopper.outlet_diameter = 0.3 m is below 6 particle diameters" -- "$HF" theory --set hopper.outlet_diameter=0.3
expect 0 "warning: hopper.diameter = 2 m is below 2.5 outlet diameters" -- "$HF" theory --set hopper.diameter=2
expect 0 "warning: hopper.fill_height = 2 m is below the hopper diameter" -- "$HF" theory --set hopper.fill_height=2
# inline comments with # are allowed
printf '[particles]\ndiameter = 0.05   # m\n' > "$tmp/comment.ini"
expect 0 "particle diameter d +0.05 m" -- "$HF" theory "$tmp/comment.ini"

# JSON: the issue's keys, physical bounds; scaling through --scale
PY=$(command -v python3)
"$HF" theory --json --scale 1e-3 > "$tmp/t.json" || bad "theory --json failed"
"$PY" - "$tmp/t.json" <<'PYEOF' && ok || bad "theory --json content"
import json, sys, math
j = json.load(open(sys.argv[1]))
for key in ["stokes_number", "k", "tau_i", "tau_eta", "bulk_density", "Q_beverloo", "Q_gas",
            "Q_terminal", "Q_crewdson", "Q_altenkirch"]:
    assert key in j, key
assert abs(j["particle_diameter"] - 62.5e-6) < 1e-18
assert abs(j["k"] * j["stokes_number"] ** 2 - 1) < 1e-12
assert 0 < j["Q_gas"] <= min(j["Q_beverloo"], j["Q_terminal"])
assert [a["alpha"] for a in j["Q_altenkirch"]] == [-1, 0, 1]
assert abs(j["bulk_density"] - 0.56 * 2700) < 1e-9
PYEOF

# Table I as CSV: ten rows, Q_gas <= min(Q_bev, Q_t), Eq. (25) = Eq. (26)
"$HF" theory --table1 --csv > "$tmp/t1.csv" || bad "--table1 --csv failed"
"$PY" - "$tmp/t1.csv" <<'PYEOF' && ok || bad "--table1 content"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 10, len(rows)
assert [float(r["scale"]) for r in rows][0] == 1.0 and float(rows[-1]["scale"]) == 1e-4
for r in rows:
    q, qc = float(r["Q_gas"]), float(r["Q_gas_closed_form"])
    assert abs(q - qc) <= 1e-10 * q
    assert q <= min(float(r["Q_beverloo"]), float(r["Q_terminal"]))
PYEOF
expect 0 '"Q_altenkirch_p1"' -- "$HF" theory --table1 --json
expect 0 "^1,0.0625,1," -- "$HF" theory --scales 1,0.5 --csv
expect 2 "'x' is not a positive number" -- "$HF" theory --scales 1,x
long=$(seq -f '%.0f' 1 200 | sed 's/^/1e-3*/' | awk -F'*' '{printf "%s%.6g", (NR>1?",":""), $1*$2}')
[[ $("$HF" theory --scales "$long" --csv | wc -l) -eq 201 ]] && ok || bad "--scales with 200 values"

# Fig. 3 profiles: at St = 100 the profile is the no-drag one, at r = 1 all vanish
"$HF" theory --profile --csv --points 11 > "$tmp/p.csv" || bad "--profile failed"
"$PY" - "$tmp/p.csv" <<'PYEOF' && ok || bad "--profile content"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 11
for r in rows:
    assert abs(float(r["St_100"]) - float(r["no_drag"])) < 0.02
    assert float(r["St_0.1"]) <= float(r["St_1"]) <= float(r["St_10"]) + 1e-12
assert all(abs(float(v)) < 1e-12 for k, v in rows[-1].items() if k != "r")
PYEOF

# config: prints units and origins, and its output is valid input that gives the same values
"$HF" config --set hopper.diameter=4 > "$tmp/eff.ini" || bad "config failed"
grep -Eq "^diameter = 4 +; m, hopper \(cylinder\) diameter D \[--set" "$tmp/eff.ini" && ok || bad "config origin"
# (the values: a comment that would take its line past 199 characters, as a long origin
# can, is printed on the line before)
"$HF" config "$tmp/eff.ini" | grep -v '^;' | sed 's/ *;.*//' > "$tmp/a"
grep -v '^;' "$tmp/eff.ini" | sed 's/ *;.*//' > "$tmp/b"
diff -q "$tmp/a" "$tmp/b" >/dev/null && ok || { bad "config round trip"; diff "$tmp/a" "$tmp/b" | head; }

# the shipped template is the defaults written out
a=$("$HF" theory --json "$HF_SOURCE_DIR/examples/paper-theory.ini" | grep -v '"version"')
b=$("$HF" theory --json | grep -v '"version"')
[[ "$a" == "$b" ]] && ok || bad "examples/paper-theory.ini differs from the defaults"

echo "$passes passed, $fails failed"
[[ $fails -eq 0 ]]
