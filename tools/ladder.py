#!/usr/bin/python3
"""The ladder of controls of issue 15: what closes the gap between the simulated flow rate in
gas and Eq. (25). Reads sweep folders (`hopperflow sweep ... --out DIR/rN`), one per rung,
each rung defined by its runs' summary.json (gas_drag, gas_solve, pressure_gradient_force),
and writes the table of docs/results.md and the figures with the rungs overlaid.

    /usr/bin/python3 tools/ladder.py DIR [--hopperflow PATH] [--out DIR]

DIR holds the rung folders (any names; each a sweep folder with s<scale>_gas runs; the
vacuum runs s<scale>_vacuum may be in any of them). Prints a Markdown table, one row per gas
run: St (Eq. 19 with the run's hemisphere density and the rung's alpha: 0 for a gas held at
rest, -1 otherwise), Q with its standard error, Eq. (25) at that alpha and Q over it, Eq. (25)
at the alpha measured inside the hemisphere and Q over that, the simulation's force on a
hemisphere particle over Stokes's at the same slip (measured: hemisphere_force_over_stokes;
runs without it get force_factor's estimate, marked ~) and Q over Eq. (25) with the
viscosity times that factor at the measured alpha (the theory with the model's force),
Q_vacuum/Q, the hemisphere's
voidage, its alpha (gas over solid volume flux density) and the outlet's, the mean slip over
the theory's |v| (1 - alpha (1 - eps)/eps), and the outlet profile's centre over Eq. (24).
Writes fig6b_ladder.png (Q against d per rung, with Eq. 25 at alpha = -1 and 0 and Eq. 28),
fig7_ladder.png (Q_vacuum/Q_gas against St per rung, with Eq. 14/Eq. 25) and
fig3_ladder.png (the outlet profiles of each rung at one scale against Eq. 24).
"""
import argparse
import atexit
import json
import math
import os
import subprocess
import sys
import tempfile

from plot_sweep import lambert_v, rows_of, theory_curves
from results_table import base_value

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("ladder.py: matplotlib is missing; run scripts/install-deps "
             "(Debian package python3-matplotlib) and call /usr/bin/python3")


def rung_name(s):
    """The rung a gas run belongs to, from what its summary says it ran with."""
    name = s.get("gas_drag", "difelice")
    if not s.get("gas_solve", True):
        name += ", gas at rest"
    else:
        name += ", PGF" if s.get("pressure_gradient_force", True) else ", no PGF"
    return name


ORDER = ["stokes, gas at rest", "stokes, no PGF", "stokes, PGF", "difelice_paper, PGF",
         "difelice, PGF"]


def load(top):
    """Gas runs as dicts (summary + folder), and the vacuum summaries by scale."""
    gas, vac = [], {}
    for rung in sorted(os.listdir(top)):
        rd = os.path.join(top, rung)
        if not os.path.isdir(rd):
            continue
        for name in sorted(os.listdir(rd)):
            sp = os.path.join(rd, name, "summary.json")
            if not (name.startswith("s") and os.path.exists(sp)):
                continue
            s = json.load(open(sp))
            s["dir"] = os.path.join(rd, name)
            if s.get("gas"):
                s["rung"] = rung_name(s)
                gas.append(s)
            else:
                vac[round(math.log10(s["scale"]), 6)] = s
    return gas, vac


_clean = {}


def base_of(run):
    """The run's sweep configuration (DIR/base.ini) without its comments, in a temporary file:
    a base.ini written by another version may carry comment lines this one's reader refuses
    as too long."""
    path = os.path.join(os.path.dirname(run["dir"]), "base.ini")
    if path not in _clean:
        f = tempfile.NamedTemporaryFile("w", suffix=".ini", delete=False)
        for line in open(path):
            f.write(line.split(";", 1)[0].rstrip() + "\n")
        f.close()
        atexit.register(os.unlink, f.name)
        _clean[path] = f.name
    return _clean[path]


def theory_at(hf, run, alpha, viscosity=None):
    """Eq. (25) for a run's scale and hemisphere density at the given alpha (and viscosity)."""
    cmd = [hf, "theory", base_of(run),
           "--scale", f"{run['scale']:.9g}", "--json",
           "--set", f"theory.bulk_density={run['bulk_density_hemisphere']:.9g}",
           "--set", f"theory.voidage={run['hemisphere_voidage']:.9g}",
           "--set", f"theory.alpha={alpha:.9g}"]
    if viscosity:
        cmd += ["--set", f"gas.viscosity={viscosity:.9g}"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        return None
    return json.loads(out.stdout)


def force_factor(run):
    """The simulation's force on a particle over the Stokes drag of Eq. (15) at the same slip,
    at the hemisphere's voidage eps and mean slip q (the law linearised there):
      stokes 1; difelice (P(Re)/24) eps^(1-chi(Re)), Re = rho d eps q / eta; difelice_paper
      (P(Re)/24) eps^(2-chi(Re)), Re = rho d q / eta, P = Re C_d (src/coupling/drag.c);
    times 1/eps with the pressure-gradient force: in quasi-steady gas -grad p = n F_d / eps
    (the gas's momentum balance, the fixed bed's), so -V grad p adds (1 - eps)/eps F_d and
    the fluid's whole force is F_d / eps."""
    base = os.path.join(os.path.dirname(run["dir"]), "base.ini")
    rho, eta = base_value(base, "gas", "density"), base_value(base, "gas", "viscosity")
    eps, q, d = run["hemisphere_voidage"], abs(run["hemisphere_slip"]), run["particle_diameter"]
    law = run.get("gas_drag", "difelice")
    f = 1.0
    if law != "stokes":
        re = rho * d * q / eta * (1.0 if law == "difelice_paper" else eps)
        chi = 3.7 - 0.65 * math.exp(-0.5 * (1.5 - math.log10(re)) ** 2) if re > 0 else 3.7
        P = 27 + 0.42 * re if law == "difelice_paper" else 24 + 3 * math.sqrt(re) + 0.42 * re
        f = P / 24.0 * eps ** ((2.0 if law == "difelice_paper" else 1.0) - chi)
    if run.get("pressure_gradient_force"):
        f /= eps
    return f


def profile_centre_ratio(run):
    """The mean downward velocity of the innermost profile ring over Eq. (24) there."""
    try:
        rows = rows_of(open(os.path.join(run["dir"], "profile.csv")).read())
    except (OSError, ValueError):
        return None
    if not rows or "vz_eq24" not in rows[0] or not rows[0]["vz_eq24"]:
        return None
    return rows[0]["vz_mean"] / rows[0]["vz_eq24"]


def fmt(x, spec=".3g"):
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--hopperflow", default="build/hopperflow")
    ap.add_argument("--out", default=None, help="folder for the figures (default: DIR)")
    args = ap.parse_args()
    out = args.out or args.dir
    gas, vac = load(args.dir)
    if not gas:
        sys.exit(f"ladder.py: no gas runs with a summary.json under {args.dir}")
    rungs = [r for r in ORDER if any(g["rung"] == r for g in gas)]
    rungs += sorted({g["rung"] for g in gas} - set(rungs))
    gas.sort(key=lambda g: (rungs.index(g["rung"]), -g["scale"]))

    print("| rung | s | St | Q (kg/s) | α | Eq. (25) (kg/s) | Q / Eq. (25) | α hemisphere | "
          "Q / Eq. (25) at α hemisphere | force / Stokes | Q / Eq. (25) with that force | "
          "Q_vac / Q | ε hemisphere | α outlet | slip / theory | "
          "profile centre / Eq. (24) | steps | ended |")
    print("|" + "---|" * 18)
    for g in gas:
        q, e = g.get("flow_rate"), g.get("flow_rate_stderr")
        q_th = g.get("Q_gas_theory")
        ah = g.get("hemisphere_alpha")
        have_ah = ah is not None and math.isfinite(ah)
        th_h = theory_at(args.hopperflow, g, ah) if have_ah else None
        # the measured force over Stokes's where the run has it, else the estimate
        ff = g.get("hemisphere_force_over_stokes")
        if not have_ah:
            ff = None
        elif ff is None or not math.isfinite(ff) or ff <= 0:
            ff = force_factor(g)
            g["force_estimated"] = True
        base = os.path.join(os.path.dirname(g["dir"]), "base.ini")
        th_f = theory_at(args.hopperflow, g, ah, ff * base_value(base, "gas", "viscosity")) if ff else None
        g["ratio"] = q / q_th if q and q_th else None
        g["ratio_h"] = q / th_h["Q_gas"] if th_h and q else None
        g["ratio_f"] = q / th_f["Q_gas"] if th_f and q else None
        v = vac.get(round(math.log10(g["scale"]), 6))
        g["q_vac"] = (v["flow_rate"], v["flow_rate_stderr"]) if v else None
        qv = q and v and v["flow_rate"] / q
        print(f"| {g['rung']} | {g['scale']:g} | {fmt(g.get('stokes_number'))} | "
              f"{fmt(q, '.4g')} ± {fmt(e, '.2g')} | {fmt(g.get('theory_alpha'), 'g')} | "
              f"{fmt(q_th, '.4g')} | {fmt(g['ratio'])} ± {fmt(g['ratio'] and e / q * g['ratio'], '.2g')} | "
              f"{fmt(ah)} | {fmt(g['ratio_h'])} | {'~' if g.get('force_estimated') else ''}{fmt(ff)} | "
              f"{fmt(g['ratio_f'])} | {fmt(qv)} | "
              f"{fmt(g.get('hemisphere_voidage'))} | {fmt(g.get('gas_solid_flux_ratio'))} | "
              f"{fmt(g.get('hemisphere_slip_ratio'))} | {fmt(profile_centre_ratio(g))} | "
              f"{g.get('steps_discharge', 0):.3g} | {g.get('stop_reason', '')} |")

    # theory curves over the scales, with the mean hemisphere density of the gas runs
    base = base_of(gas[0])
    rhos = [g["bulk_density_hemisphere"] for g in gas if g.get("bulk_density_hemisphere")]
    rho_b = sum(rhos) / len(rhos)
    smin, smax = min(g["scale"] for g in gas), max(g["scale"] for g in gas)
    lo, hi = math.log10(smin) - 0.4, math.log10(smax) + 0.4
    scales = [10 ** (lo + (hi - lo) * i / 60) for i in range(61)]
    th_m1 = theory_curves(args.hopperflow, base, scales, rho_b)
    th_0 = theory_curves(args.hopperflow, base, scales, rho_b, alpha=0.0)
    dd = [r["d"] for r in th_m1]
    marks = "osD^v<>p"

    fig, ax = plt.subplots(figsize=(7.2, 5.4))
    ax.loglog(dd, [r["Q_gas"] for r in th_m1], "k-", lw=2,
              label=f"Eq. (25), α = -1 (ρ_b = {rho_b:.0f} kg/m³, mean of the runs)")
    ax.loglog(dd, [r["Q_gas"] for r in th_0], "k--", lw=1.5, label="Eq. (25), α = 0")
    ax.loglog(dd, [r["Q_terminal"] for r in th_m1], "k:", lw=1.2, label="Eq. (28), α = -1")
    ax.loglog(dd, [r["Q_beverloo"] for r in th_m1], color="grey", lw=1, label="Eq. (14)")
    for n, rung in enumerate(rungs):
        rows = [g for g in gas if g["rung"] == rung and g.get("flow_rate")]
        ax.errorbar([g["particle_diameter"] for g in rows], [g["flow_rate"] for g in rows],
                    yerr=[g["flow_rate_stderr"] for g in rows], fmt=marks[n % len(marks)],
                    color=f"C{n}", ms=6, capsize=3, label=rung)
    vrows = sorted(vac.values(), key=lambda v: v["particle_diameter"])
    if vrows:
        ax.errorbar([v["particle_diameter"] for v in vrows], [v["flow_rate"] for v in vrows],
                    yerr=[v["flow_rate_stderr"] for v in vrows], fmt="ks", mfc="none", ms=6,
                    capsize=3, label="vacuum")
    ax.set_xlabel("particle diameter d (m)")
    ax.set_ylabel("discharge rate Q (kg/s)")
    ax.set_title("Flow rate with gas, the ladder of controls (Fig. 6b)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig6b_ladder.png"), dpi=150)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.8))
    ax.semilogx([r["stokes_number"] for r in th_m1], [r["Q_beverloo"] / r["Q_gas"] for r in th_m1],
                "k-", label="Eq. (14) / Eq. (25), α = -1")
    ax.semilogx([r["stokes_number"] for r in th_m1], [a["Q_beverloo"] / b["Q_gas"] for a, b in zip(th_m1, th_0)],
                "k--", label="Eq. (14) / Eq. (25), α = 0 (same St axis)")
    for n, rung in enumerate(rungs):
        rows = [g for g in gas if g["rung"] == rung and g.get("flow_rate") and g["q_vac"]]
        ratio = [g["q_vac"][0] / g["flow_rate"] for g in rows]
        err = [r * math.hypot(g["q_vac"][1] / g["q_vac"][0], g["flow_rate_stderr"] / g["flow_rate"])
               for r, g in zip(ratio, rows)]
        # St on the α = -1 axis for every rung, so that the rungs share the theory's abscissa
        st = [g["stokes_number"] * (g["hemisphere_voidage"] if g.get("theory_alpha") == 0 else 1.0)
              for g in rows]
        ax.errorbar(st, ratio, yerr=err, fmt=marks[n % len(marks)], color=f"C{n}", capsize=3,
                    label=rung)
    ax.axvline(10.0, color="grey", ls=":", label="St = 10")
    ax.set_yscale("log")
    ax.set_xlabel("Stokes number St (Eq. 19, α = -1, the run's ρ_b)")
    ax.set_ylabel("Q (vacuum) / Q (gas)")
    ax.set_title("Inertial to viscous transition, the ladder of controls (Fig. 7)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=7.5, loc="upper right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig7_ladder.png"), dpi=150)
    plt.close(fig)

    # Fig. 3: each rung at the middle scale of the study
    mid = sorted({g["scale"] for g in gas})[len({g["scale"] for g in gas}) // 2]
    fig, ax = plt.subplots(figsize=(7, 4.8))
    fine = [i / 200 for i in range(201)]
    ax.plot(fine, [(1 - r * r) ** 0.25 for r in fine], color="grey", lw=1.5, label="no drag, Eq. (13)")
    for n, rung in enumerate(rungs):
        for g in gas:
            if g["rung"] != rung or g["scale"] != mid:
                continue
            try:
                prof = rows_of(open(os.path.join(g["dir"], "profile.csv")).read())
            except OSError:
                continue
            RB, gr = g["beverloo_diameter"] / 2, g["gravity"]
            norm = math.sqrt(2 * gr * RB)
            k = 1.0 / g["stokes_number"] ** 2
            ax.plot([p["r_over_RB"] for p in prof], [-p["vz_mean"] / norm for p in prof],
                    marks[n % len(marks)], color=f"C{n}", ms=4,
                    label=f"{rung} (St = {g['stokes_number']:.2g})")
            ax.plot(fine, [lambert_v(k * math.sqrt(1 - x * x)) / math.sqrt(2 * k) for x in fine],
                    "-", color=f"C{n}", lw=1)
    ax.set_xlabel(r"radius / $R_B$")
    ax.set_ylabel(r"downward velocity / $\sqrt{2 g R_B}$")
    ax.set_title(f"Outlet profiles at s = {mid:g} against Eq. (24) (lines, each rung's St)")
    ax.set_xlim(0, 1.25)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig3_ladder.png"), dpi=150)
    plt.close(fig)
    for name in ("fig6b_ladder", "fig7_ladder", "fig3_ladder"):
        print("wrote", os.path.join(out, name + ".png"), file=sys.stderr)


if __name__ == "__main__":
    main()
