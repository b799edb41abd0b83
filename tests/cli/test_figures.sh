#!/usr/bin/env bash
# The theory figures are drawn and are non-trivial PNG files.
set -eu
HF=${1:?usage: test_figures.sh path/to/hopperflow}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 "$HF_SOURCE_DIR/tools/plot_theory.py" --hopperflow "$HF" --out "$tmp" >/dev/null
n=0
for f in fig3_profiles fig6_theory fig7_theory; do
  p="$tmp/$f.png"
  if [[ -s $p && $(head -c 8 "$p" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a && $(stat -c %s "$p") -gt 20000 ]]; then
    n=$((n + 1))
  else
    echo "FAIL: $p missing or not a PNG of plausible size"
  fi
done
echo "$n passed, $((3 - n)) failed"
[[ $n -eq 3 ]]
