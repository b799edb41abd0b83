#!/usr/bin/python3
"""The fluidisation curve of a fluidised_bed run folder (`hopperflow run ... --out DIR`).

    /usr/bin/python3 tools/plot_fluidised_bed.py DIR

Reads DIR/summary.json and DIR/curve.csv (written by src/cases/fluidised_bed.c) and writes
DIR/fluidised_bed.png: the pressure drop against the superficial velocity, rising and falling
branches with their error bars, the bed's buoyant weight per area, the fixed-bed lines of
Ergun and of the drag model at the packed voidage and height, and U_mf (the curve's, Wen-Yu's,
Ergun's); beside it the bed voidage against U with the model's homogeneous expansion.
Needs Debian's python3-matplotlib (scripts/install-deps installs it).
"""
import csv
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_fluidised_bed.py: matplotlib is missing; run scripts/install-deps "
             "(Debian package python3-matplotlib) and call /usr/bin/python3")


def ergun(rho, eta, d, eps, U):
    return (150 * eta * (1 - eps) ** 2 * U / (eps ** 3 * d * d)
            + 1.75 * rho * (1 - eps) * U * U / (eps ** 3 * d))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    s = json.load(open(os.path.join(out, "summary.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "curve.csv"))))
    if not rows:
        sys.exit("plot_fluidised_bed.py: curve.csv has no rows")
    W = s["bed_weight_per_area"]
    rho, eta, d = s["gas_density"], s["gas_viscosity"], s["particle_diameter"]
    eps0, H0 = s["packed_bed_voidage"], s["packed_bed_height"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    umax = max(float(r["U"]) for r in rows) * 1.1
    us = [umax * k / 200 for k in range(1, 201)]
    ax.plot(us, [ergun(rho, eta, d, eps0, u) * H0 for u in us], "k:", lw=1,
            label=f"Ergun, packed bed (eps {eps0:.3f}, H {H0 * 1e3:.3g} mm)")
    # the model's fixed-bed line: the stages' own prediction scaled to the packed bed is not
    # available in closed form here, so draw it through the stages that are below W
    ax.axhline(W, color="0.4", lw=1, label=f"buoyant weight per area {W:.4g} Pa")
    for branch, mk, col in (("up", "o-", "C0"), ("down", "s--", "C3")):
        b = [r for r in rows if r["branch"] == branch]
        if b:
            ax.errorbar([float(r["U"]) for r in b], [float(r["pressure_drop"]) for r in b],
                        yerr=[float(r["pressure_drop_stderr"] or "nan") for r in b], fmt=mk,
                        color=col, ms=4, capsize=2, label=f"simulation, U {branch}")
            ax.plot([float(r["U"]) for r in b], [float(r["pressure_drop_model"]) for r in b],
                    "x", color=col, ms=5, label=f"drag model at the stage's voidage ({branch})")
    for key, ls, name in (("minimum_fluidisation_velocity", "-", "curve"),
                          ("minimum_fluidisation_velocity_wen_yu", "-.", "Wen-Yu"),
                          ("minimum_fluidisation_velocity_ergun", ":", "Ergun")):
        v = s.get(key)
        if v is not None and isinstance(v, (int, float)) and math.isfinite(v) and v < umax:
            ax.axvline(v, color="C2", ls=ls, lw=1, label=f"U_mf {name} {v:.3g} m/s")
    ax.set_xlim(0, umax)
    ax.set_ylim(0, 1.6 * W)
    ax.set_xlabel("superficial velocity U (m/s)")
    ax.set_ylabel("pressure drop (Pa)")
    ax.set_title(f"{s['particles']} particles, d = {d * 1e3:.3g} mm, "
                 f"{s['particle_density']:.0f} kg/m^3")
    ax.legend(fontsize=7, loc="lower right")
    for branch, mk, col in (("up", "o-", "C0"), ("down", "s--", "C3")):
        b = [r for r in rows if r["branch"] == branch]
        if b:
            bx.plot([float(r["U"]) for r in b], [float(r["bed_voidage"]) for r in b], mk,
                    color=col, ms=4, label=f"simulation, U {branch}")
    # the homogeneous expansion holds above minimum fluidisation only
    umf = s.get("minimum_fluidisation_velocity_model")
    ex = sorted((float(r["U"]), float(r["voidage_expansion_model"])) for r in rows
                if umf is None or float(r["U"]) >= umf)
    if ex:
        bx.plot([e[0] for e in ex], [e[1] for e in ex], "k:",
                label="drag law's homogeneous expansion above its U_mf (Richardson-Zaki form)")
    bx.set_xlabel("superficial velocity U (m/s)")
    bx.set_ylabel("bed voidage 1 - N V_p / (A H)")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fluidised_bed.png"), dpi=120)


if __name__ == "__main__":
    main()
