#!/usr/bin/python3
"""The table of docs/results.md from a sweep folder (`hopperflow sweep ... --out DIR`).

    /usr/bin/python3 tools/results_table.py DIR

Reads DIR/sweep.csv and each run's summary.json and prints, as Markdown: per scale the
Stokes number, the vacuum and gas flow rates with their standard errors, the Beverloo
constant C of the vacuum run, the ratio Q_vacuum / Q_gas, Eq. (25) and Eq. (28) with the gas
run's measured bulk density and the measured / Eq. (25) ratio; then the least-squares slope of
log Q_vacuum against log d (5/2 expected) with its standard error, and the spread of C.
Only the standard library.
"""
import csv
import json
import math
import os
import sys


def fit_slope(x, y, w):
    """Weighted least squares of y = a + b x; returns b and its standard error."""
    sw = sum(w)
    mx = sum(wi * xi for wi, xi in zip(w, x)) / sw
    my = sum(wi * yi for wi, yi in zip(w, y)) / sw
    sxx = sum(wi * (xi - mx) ** 2 for wi, xi in zip(w, x))
    sxy = sum(wi * (xi - mx) * (yi - my) for wi, xi, yi in zip(w, x, y))
    b = sxy / sxx
    return b, math.sqrt(1.0 / sxx)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    rows = list(csv.DictReader(open(os.path.join(d, "sweep.csv"))))
    runs = {}
    for r in rows:
        s, g = float(r["scale"]), int(r["gas"])
        name = f"s{s:.6g}_{'gas' if g else 'vacuum'}"
        summ = json.load(open(os.path.join(d, name, "summary.json")))
        runs[(s, g)] = (r, summ)
    scales = sorted({k[0] for k in runs}, reverse=True)
    print("| s | d (m) | St | Q vacuum (kg/s) | C vacuum | Q gas (kg/s) | Q_vac / Q_gas "
          "| Eq. (14) / Eq. (25) | Eq. (25) (kg/s) | Eq. (28) (kg/s) | gas / Eq. (25) "
          "| gas run ended |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    xs, ys, ws, cs = [], [], [], []
    for s in scales:
        v = runs.get((s, 0))
        g = runs.get((s, 1))
        dd = float((v or g)[0]["d"])
        st = float((g or v)[0]["St"])
        cells = [f"{s:g}", f"{dd:.4g}", f"{st:.3g}"]
        if v:
            q, e = float(v[0]["flow_rate"]), float(v[0]["flow_rate_stderr"])
            c, ce = v[1]["beverloo_C"], v[1]["beverloo_C_stderr"]
            cells += [f"{q:.4g} ± {e:.2g}", f"{c:.3f} ± {ce:.3f}"]
            if q > 0 and e > 0:
                xs.append(math.log(dd))
                ys.append(math.log(q))
                ws.append((q / e) ** 2)
                cs.append(c)
        else:
            cells += ["-", "-"]
        if g:
            q, e = float(g[0]["flow_rate"]), float(g[0]["flow_rate_stderr"])
            cells.append(f"{q:.4g} ± {e:.2g}")
            if v:
                qv, ev = float(v[0]["flow_rate"]), float(v[0]["flow_rate_stderr"])
                r = qv / q
                cells.append(f"{r:.3g} ± {r * math.hypot(ev / qv, e / q):.2g}")
            else:
                cells.append("-")
            q25, q28 = float(g[0]["Q_gas"]), float(g[0]["Q_terminal"])
            cells.append(f"{float(g[0]['Q_beverloo']) / q25:.3g}")
            cells += [f"{q25:.4g}", f"{q28:.4g}", f"{q / q25:.3f}", g[1].get("stop_reason", "")]
        else:
            cells += ["-"] * 7
        print("| " + " | ".join(cells) + " |")
    if len(xs) >= 2:
        b, be = fit_slope(xs, ys, ws)
        print(f"\nVacuum: slope of log Q against log d = {b:.4f} ± {be:.4f} (5/2 expected); "
              f"C from {min(cs):.3f} to {max(cs):.3f} over {len(cs)} scales "
              f"(mean {sum(cs) / len(cs):.3f}; pi/5 = {math.pi / 5:.4f}).")


if __name__ == "__main__":
    main()
