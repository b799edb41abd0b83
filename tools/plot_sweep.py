#!/usr/bin/python3
"""Figures of a scaling study (`hopperflow sweep ... --out DIR`): the paper's Figs. 6, 7 and 3.

    /usr/bin/python3 tools/plot_sweep.py DIR [--hopperflow PATH]

Reads DIR/sweep.csv (one row per run: scale, d, St, gas, flow_rate, flow_rate_stderr,
bulk_density_hemisphere, Q_beverloo, Q_gas, Q_terminal, wall_seconds), DIR/base.ini (the
sweep's configuration, for the theory curves) and each run's profile.csv and summary.json;
writes DIR/fig6a.png (Q against d, vacuum and gas, with Eq. 14, Eq. 25, Crewdson and
Altenkirch), fig6b.png (gas only, with Eq. 28), fig7.png (Q_vacuum/Q_gas against St) and
fig3.png (simulated outlet profiles against Eq. 24). The theory curves use the mean bulk
density measured in the runs.
"""
import argparse
import csv
import io
import json
import math
import os
import subprocess
import sys

from results_table import base_value, difelice_factor, outlet_rate

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_sweep.py: matplotlib is missing; run scripts/install-deps "
             "(Debian package python3-matplotlib) and call /usr/bin/python3")


def rows_of(text):
    return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(io.StringIO(text))]


def theory_curves(hf, base, scales, rho_b, viscosity=None, alpha=None):
    """The theory at each scale with the measured bulk density rho_b and the voidage it
    implies, 1 - rho_b / rho_p (base.ini lists theory.voidage: setting rho_b alone would keep
    its 0.44 in the drag time scale of Eq. 19)."""
    cmd = [hf, "theory", base, "--scales", ",".join(f"{s:.6g}" for s in scales), "--csv"]
    if rho_b:
        eps_b = 1.0 - rho_b / base_value(base, "particles", "density")
        cmd += ["--set", f"theory.bulk_density={rho_b:.9g}", "--set", f"theory.voidage={eps_b:.9g}"]
    if alpha is not None:
        cmd += ["--set", f"theory.alpha={alpha:.9g}"]
    if viscosity:
        cmd += ["--set", f"gas.viscosity={viscosity:.9g}"]
    return rows_of(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


def lambert_v(a):
    """1 + W0(-exp(-1-a)), the root v of -ln(1-v) - v = a (as src/theory/lambert.c).

    Solved for w = -ln(1-v): f(w) = w - 1 + exp(-w) - a is increasing and convex for w > 0,
    so Newton from a w where f > 0 falls monotonically onto the root for every a > 0;
    v = -expm1(-w) never rounds to 1, so nothing takes the log of 0."""
    if not a > 0:
        return 0.0
    def g(w):  # w - 1 + exp(-w), by its series where the difference would cancel
        if w > 0.1:
            return w + math.expm1(-w)
        term, total, k = -w, 0.0, 1
        while abs(term) > 1e-18 * w * w:
            k += 1
            term *= -w / k
            total += term
        return total

    w = a + 1.0 if a > 0.25 else 2.0 * math.sqrt(a)  # f(w) > 0 at both
    for _ in range(200):
        f = g(w) - a
        step = f / -math.expm1(-w)
        w_new = w - step
        if not w_new < w:  # monotone from the right: no further progress is round-off
            break
        w = w_new
    return -math.expm1(-w)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--hopperflow", default="build/hopperflow")
    args = ap.parse_args()
    d = args.dir
    with open(os.path.join(d, "sweep.csv")) as f:
        runs = rows_of(f.read())
    if not runs:
        sys.exit("plot_sweep.py: no finished runs in sweep.csv")
    vac = sorted([r for r in runs if r["gas"] == 0], key=lambda r: r["d"])
    gas = sorted([r for r in runs if r["gas"] == 1], key=lambda r: r["d"])
    # gas runs without a steady window at the plane (slow discharges that ended at
    # run.max_steps): the flow out of the hopper, from `hopperflow analyse --series outlet`,
    # drawn as open symbols
    gas_out = []
    for r in gas:
        if math.isfinite(r["flow_rate"]):
            continue
        out = outlet_rate(args.hopperflow, os.path.join(d, f"s{r['scale']:.6g}_gas"))
        if out:
            gas_out.append(dict(r, flow_rate=out[0], flow_rate_stderr=out[1]))
    gas = [r for r in gas if math.isfinite(r["flow_rate"])]
    rhos = [r["bulk_density_hemisphere"] for r in runs if r["bulk_density_hemisphere"] > 0]
    rho_b = sum(rhos) / len(rhos) if rhos else None
    smin, smax = min(r["scale"] for r in runs), max(r["scale"] for r in runs)
    lo, hi = math.log10(smin) - 0.3, math.log10(smax) + 0.3
    scales = [10 ** (lo + (hi - lo) * i / 80) for i in range(81)]
    base = os.path.join(d, "base.ini")
    th = theory_curves(args.hopperflow, base, scales, rho_b)
    th_df, label_df = None, ""
    if rho_b:
        eps_b = 1.0 - rho_b / base_value(base, "particles", "density")
        factor = difelice_factor(eps_b)
        th_df = theory_curves(args.hopperflow, base, scales, rho_b,
                              base_value(base, "gas", "viscosity") * factor)
        label_df = f"Eq. (25), drag × ε_b^(1-χ) = {factor:.2f} (Di Felice, Re → 0)"
    dd = [r["d"] for r in th]
    label_rho = f" (rho_b = {rho_b:.0f} kg/m³ measured)" if rho_b else ""

    def sims(ax, rows, fmt, label, **kw):
        if rows:
            ax.errorbar([r["d"] for r in rows], [r["flow_rate"] for r in rows],
                        yerr=[r["flow_rate_stderr"] for r in rows], fmt=fmt, ms=6, capsize=3,
                        label=label, **kw)

    # Fig. 6a
    fig, ax = plt.subplots(figsize=(7, 5.2))
    ax.loglog(dd, [r["Q_beverloo"] for r in th], "k-", lw=2, label="Eq. (14), C = π/5" + label_rho)
    ax.loglog(dd, [r["Q_gas"] for r in th], "C3-", lw=2, label="Eq. (25)")
    ax.loglog(dd, [r["Q_crewdson"] for r in th], "C0--", label="Crewdson, Eq. (4)")
    for key, ls, a in (("Q_altenkirch_m1", "-.", "-1"), ("Q_altenkirch_0", (0, (5, 2, 1, 2)), "0"),
                       ("Q_altenkirch_p1", (0, (1, 1)), "+1")):
        ax.loglog(dd, [r[key] for r in th], color="C2", ls=ls, label=f"Altenkirch, Eq. (6), α = {a}")
    sims(ax, vac, "ks", "simulation, vacuum")
    sims(ax, gas, "C3o", "simulation, gas")
    sims(ax, gas_out, "C3o", "simulation, gas, through the outlet (no steady window at the plane)", mfc="none")
    ax.set_xlabel("particle diameter d (m)")
    ax.set_ylabel("discharge rate Q (kg/s)")
    ax.set_title("Flow rate against particle size (Fig. 6a)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig6a.png"), dpi=150)
    plt.close(fig)

    # Fig. 6b
    fig, ax = plt.subplots(figsize=(7, 5.2))
    ax.loglog(dd, [r["Q_gas"] for r in th], "C3-", lw=2, label="Eq. (25)" + label_rho)
    ax.loglog(dd, [r["Q_terminal"] for r in th], "C3:", lw=1.5, label="terminal rate, Eq. (28)")
    if th_df:
        ax.loglog(dd, [r["Q_gas"] for r in th_df], "C1--", lw=1.5, label=label_df)
    sims(ax, gas, "C3o", "simulation, gas")
    sims(ax, gas_out, "C3o", "simulation, gas, through the outlet (no steady window at the plane)", mfc="none")
    ax.set_xlabel("particle diameter d (m)")
    ax.set_ylabel("discharge rate Q (kg/s)")
    ax.set_title("Flow rate with gas (Fig. 6b)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=9, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig6b.png"), dpi=150)
    plt.close(fig)

    # Fig. 7
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.semilogx([r["stokes_number"] for r in th], [r["Q_beverloo"] / r["Q_gas"] for r in th],
                "k-", label="Eq. (14) / Eq. (25)")
    if th_df:
        ax.semilogx([r["stokes_number"] for r in th], [r["Q_beverloo"] / q["Q_gas"] for r, q in zip(th, th_df)],
                    "C1--", label=label_df.replace("Eq. (25)", "Eq. (14) / Eq. (25)"))
    for rows, kw, label in ((gas, {}, "simulations"),
                            (gas_out, {"mfc": "none"}, "simulations, gas through the outlet")):
        pairs = [(v, g) for v in vac for g in rows
                 if abs(v["scale"] - g["scale"]) < 1e-12 * v["scale"]]
        if not pairs:
            continue
        st = [g["St"] for v, g in pairs]
        ratio = [v["flow_rate"] / g["flow_rate"] for v, g in pairs]
        err = [q * math.hypot(v["flow_rate_stderr"] / v["flow_rate"],
                              g["flow_rate_stderr"] / g["flow_rate"]) for q, (v, g) in zip(ratio, pairs)]
        ax.errorbar(st, ratio, yerr=err, fmt="C3o", capsize=3, label=label, **kw)
    ax.axvline(10.0, color="grey", ls="--", label="St = 10")
    ax.set_yscale("log")
    ax.set_xlabel("Stokes number St")
    ax.set_ylabel("Q (vacuum) / Q (gas)")
    ax.set_title("Inertial to viscous transition (Fig. 7)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=8, loc="center right")  # the small-St points sit top left
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig7.png"), dpi=150)
    plt.close(fig)

    # Fig. 3: simulated profiles (gas runs, or vacuum if none) against Eq. (24)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    fine = [i / 200 for i in range(201)]
    ax.plot(fine, [(1 - r * r) ** 0.25 for r in fine], "k-", lw=2, label="no drag, Eq. (13)")
    for n, r in enumerate(gas or vac):
        run = os.path.join(d, f"s{r['scale']:.6g}_{'gas' if r['gas'] else 'vacuum'}")
        try:
            s = json.load(open(os.path.join(run, "summary.json")))
            prof = rows_of(open(os.path.join(run, "profile.csv")).read())
        except OSError:
            continue
        RB, g = s["beverloo_diameter"] / 2, s["gravity"]
        k = 1.0 / r["St"] ** 2 if r["St"] > 0 else 0.0
        color = f"C{n % 10}"
        ax.plot([p["r_over_RB"] for p in prof], [-p["vz_mean"] / math.sqrt(2 * g * RB) for p in prof],
                "o", color=color, ms=4, label=f"simulation, St = {r['St']:.3g}")
        if k > 0:
            ax.plot(fine, [lambert_v(k * math.sqrt(1 - x * x)) / math.sqrt(2 * k) for x in fine],
                    "-", color=color, lw=1)
    ax.set_xlabel(r"radius / $R_B$")
    ax.set_ylabel(r"downward velocity / $\sqrt{2 g R_B}$")
    ax.set_title("Outlet profiles against Eq. (24) (Fig. 3)")
    ax.set_xlim(0, 1.25)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig3.png"), dpi=150)
    plt.close(fig)
    for name in ("fig6a", "fig6b", "fig7", "fig3"):
        print("wrote", os.path.join(d, name + ".png"))


if __name__ == "__main__":
    main()
