#!/usr/bin/python3
"""The table of docs/results.md from a sweep folder (`hopperflow sweep ... --out DIR`).

    /usr/bin/python3 tools/results_table.py DIR [--hopperflow=PATH]

Reads each run's summary.json (and DIR/sweep.csv when there) and prints, as Markdown: per scale the
Stokes number, the vacuum and gas flow rates with their standard errors, the Beverloo
constant C of the vacuum run, the ratio Q_vacuum / Q_gas, Eq. (25) and Eq. (28) with the gas
run's measured bulk density and the measured / Eq. (25) ratio; then the least-squares slope of
log Q_vacuum against log d (5/2 expected) with its standard error, and the spread of C.
Only the standard library.
"""
import configparser
import csv
import json
import math
import os
import subprocess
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


def run_rows(d):
    """(scale, gas) -> (row, summary) for every run folder with a summary.json; row holds the
    sweep.csv fields (from sweep.csv when it lists the run, else from the summary)."""
    listed = {}
    path = os.path.join(d, "sweep.csv")
    if os.path.exists(path):
        for r in csv.DictReader(open(path)):
            listed[(float(r["scale"]), int(r["gas"]))] = r
    runs = {}
    for name in sorted(os.listdir(d)):
        sp = os.path.join(d, name, "summary.json")
        if not (name.startswith("s") and os.path.exists(sp)):
            continue
        summ = json.load(open(sp))
        key = (float(summ["scale"]), 1 if summ.get("gas") else 0)
        row = listed.get(key) or {
            "d": summ["particle_diameter"], "St": summ.get("stokes_number"),
            "flow_rate": summ.get("flow_rate"), "flow_rate_stderr": summ.get("flow_rate_stderr"),
            "Q_gas": summ.get("Q_gas_theory"), "Q_terminal": summ.get("Q_terminal_theory"),
            "Q_beverloo": summ.get("Q_beverloo")}
        runs[key] = (row, summ)
    return runs


def num(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


# The simulation's drag is Di Felice's: at small Re it is the Stokes drag of Eq. (15) times
# eps^(1 - chi), chi -> 3.7. Eq. (25) with the viscosity times that factor, at the measured
# hemisphere voidage, is the theory with the simulation's drag law (not the paper's curve).
CHI_LOW_RE = 3.7


def difelice_factor(eps_b):
    """Di Felice's drag over the Stokes drag of Eq. (15) as Re -> 0, at voidage eps_b."""
    return eps_b ** (1.0 - CHI_LOW_RE)


def base_value(base, section, key):
    """A value of a sweep's effective configuration (DIR/base.ini)."""
    cp = configparser.ConfigParser(inline_comment_prefixes=(";",))
    cp.read(base)
    return float(cp[section][key].split()[0])


def difelice_q25(hf, d, scale, summ):
    """Eq. (25) at the gas run's measured bulk density with the viscosity times Di Felice's
    eps_b^(1 - chi): the theory with the simulation's drag law (None when unavailable)."""
    base = os.path.join(d, "base.ini")
    rho_b, rho_p = summ.get("bulk_density_hemisphere"), summ.get("particle_density")
    if not (hf and os.path.exists(base) and rho_b and rho_p):
        return None
    eta = base_value(base, "gas", "viscosity") * difelice_factor(1.0 - rho_b / rho_p)
    out = subprocess.run([hf, "theory", base, "--scale", f"{scale:.9g}", "--json",
                          "--set", f"theory.bulk_density={rho_b:.9g}",
                          "--set", f"gas.viscosity={eta:.9g}"],
                         capture_output=True, text=True)
    return json.loads(out.stdout)["Q_gas"] if out.returncode == 0 else None


def outlet_rate(hf, run):
    """(Q, stderr) of the flow out of the hopper of a run, or None (no steady window)."""
    if not hf:
        return None
    out = subprocess.run([hf, "analyse", run, "--series", "outlet", "--json"],
                         capture_output=True, text=True)
    if out.returncode != 0:
        return None
    r = json.loads(out.stdout)
    return (r["flow_rate"], r["flow_rate_stderr"]) if r["steady"] else None


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--hopperflow=")]
    hfs = [a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--hopperflow=")]
    if len(args) != 1:
        sys.exit(__doc__)
    d = args[0]
    hf = hfs[0] if hfs else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                         "build", "hopperflow")
    hf = hf if os.path.exists(hf) else None
    runs = run_rows(d)
    scales = sorted({k[0] for k in runs}, reverse=True)
    print("| s | d (m) | St | Q vacuum (kg/s) | C vacuum | Q gas (kg/s) | Q_vac / Q_gas "
          "| Eq. (14) / Eq. (25) | the same, Di Felice drag | Eq. (25) (kg/s) | Eq. (28) (kg/s) "
          "| gas / Eq. (25) | gas run ended |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    xs, ys, ws, cs = [], [], [], []
    for s in scales:
        v = runs.get((s, 0))
        g = runs.get((s, 1))
        dd = float((v or g)[0]["d"])
        st = num((g or v)[0]["St"])
        cells = [f"{s:g}", f"{dd:.4g}", f"{st:.3g}" if st else "-"]
        qv = ev = None
        if v:
            qv, ev = num(v[0]["flow_rate"]), num(v[0]["flow_rate_stderr"])
        if qv and ev:
            c, ce = v[1]["beverloo_C"], v[1]["beverloo_C_stderr"]
            cells += [f"{qv:.4g} ± {ev:.2g}", f"{c:.3f} ± {ce:.3f}"]
            xs.append(math.log(dd))
            ys.append(math.log(qv))
            ws.append((qv / ev) ** 2)
            cs.append(c)
        else:
            cells += ["-", "-"]
        if g:
            q, e = num(g[0]["flow_rate"]), num(g[0]["flow_rate_stderr"])
            q25, q28, q14 = num(g[0]["Q_gas"]), num(g[0]["Q_terminal"]), num(g[0]["Q_beverloo"])
            where = ""
            if not (q and e):
                # no steady window at the plane: the flow out of the hopper (`hopperflow
                # analyse --series outlet`), which has no fall to the plane in it
                q, e = outlet_rate(hf, os.path.join(d, f"s{s:.6g}_gas")) or (None, None)
                where = " (outlet)"
            n = g[1].get("particles_through_plane", 0)
            if q and e:
                cells.append(f"{q:.4g} ± {e:.2g}" + (
                    f" (outlet; no steady window at the plane, {n} particles through it)"
                    if where else ""))
                if qv and ev:
                    r = qv / q
                    cells.append(f"{r:.3g} ± {r * math.hypot(ev / qv, e / q):.2g}{where}")
                else:
                    cells.append("-")
            else:
                cells.append(f"no steady window ({n} particles through the plane)")
                cells.append("-")
            cells.append(f"{q14 / q25:.3g}" if q14 and q25 else "-")
            qdf = difelice_q25(hf, d, s, g[1])
            cells.append(f"{q14 / qdf:.3g}" if q14 and qdf else "-")
            cells += [f"{q25:.4g}" if q25 else "-", f"{q28:.4g}" if q28 else "-",
                      f"{q / q25:.3f}" if q and q25 else "-", g[1].get("stop_reason", "")]
        else:
            cells += ["-"] * 8
        print("| " + " | ".join(cells) + " |")
    if len(xs) >= 2:
        b, be = fit_slope(xs, ys, ws)
        print(f"\nVacuum: slope of log Q against log d = {b:.4f} ± {be:.4f} (5/2 expected); "
              f"C from {min(cs):.3f} to {max(cs):.3f} over {len(cs)} scales "
              f"(mean {sum(cs) / len(cs):.3f}; pi/5 = {math.pi / 5:.4f}).")


if __name__ == "__main__":
    main()
