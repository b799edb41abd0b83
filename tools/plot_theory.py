#!/usr/bin/python3
"""Draw the theory figures of the paper from `hopperflow theory` output.

    /usr/bin/python3 tools/plot_theory.py [--hopperflow build/hopperflow] [--out figures] [FILE]

Writes, into the output folder:
  fig3_profiles.png  nondimensional outlet velocity profiles, Eq. (13) and Eq. (24) at
                     St = 0.1, 1, 10, 100, each divided by sqrt(2k) (the paper's Fig. 3);
  fig6_theory.png    flow rate against particle diameter over the range of Table I
                     (log-log): Eq. (14), Eq. (25), Eq. (28), Crewdson Eq. (4) and
                     Altenkirch Eq. (6) at alpha = -1, 0, 1 (the theory curves of Fig. 6),
                     with the Table I scales marked;
  fig7_theory.png    Q_beverloo / Q_gas against the Stokes number (the theory curve of Fig. 7).
An optional configuration FILE is passed on to hopperflow (its lengths are scaled).

Needs Debian's python3-matplotlib (scripts/install-deps installs it).
"""
import argparse
import csv
import io
import math
import os
import subprocess
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_theory.py: matplotlib is missing; run scripts/install-deps "
             "(Debian package python3-matplotlib) and call /usr/bin/python3")

TABLE1 = [1.0, 1e-1, 1e-2, 5e-3, 2.5e-3, 1e-3, 7.5e-4, 5e-4, 2.5e-4, 1e-4]


def run_csv(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(out))]


def fig3(hf, out):
    rows = run_csv([hf, "theory", "--profile", "--csv", "--points", "201"])
    r = [row["r"] for row in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(r, [row["no_drag"] for row in rows], "k-", lw=2.2, label="no drag, Eq. (13)")
    styles = {"St_100": ("C0", "--"), "St_10": ("C1", "-"), "St_1": ("C2", "-"),
              "St_0.1": ("C3", "-")}
    for key, (color, ls) in styles.items():
        ax.plot(r, [row[key] for row in rows], color=color, ls=ls,
                label=f"St = {key[3:]}, Eq. (24)")
    ax.set_xlabel(r"radius in the outlet plane, $r/R_B$")
    ax.set_ylabel(r"vertical velocity / $\sqrt{2 g R_B}$  (i.e. $\bar y'/\sqrt{2k}$)")
    ax.set_title("Outlet velocity profiles (paper Fig. 3)")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=9)
    fig.tight_layout()
    path = os.path.join(out, "fig3_profiles.png")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def fig6_7(hf, out, config):
    n = 121
    lo, hi = math.log10(5e-5), math.log10(2.0)
    scales = [10 ** (lo + (hi - lo) * i / (n - 1)) for i in range(n)]
    base = [hf, "theory"] + ([config] if config else [])
    rows = run_csv(base + ["--scales", ",".join(f"{s:.6g}" for s in scales), "--csv"])
    marks = run_csv(base + ["--table1", "--csv"])
    d = [row["d"] for row in rows]

    fig, ax = plt.subplots(figsize=(7.0, 5.2))
    ax.loglog(d, [row["Q_beverloo"] for row in rows], "k-", lw=2, label="Beverloo, C = π/5, Eq. (14)")
    ax.loglog(d, [row["Q_gas"] for row in rows], "C3-", lw=2, label="gas drag, Eq. (25)")
    ax.loglog(d, [row["Q_terminal"] for row in rows], "C3:", lw=1.5, label="terminal velocity, Eq. (28)")
    ax.loglog(d, [row["Q_crewdson"] for row in rows], "C0--", label="Crewdson, Eq. (4)")
    for key, ls, a in (("Q_altenkirch_m1", "-.", "-1"), ("Q_altenkirch_0", (0, (5, 2, 1, 2)), "0"),
                       ("Q_altenkirch_p1", (0, (1, 1)), "+1")):
        ax.loglog(d, [row[key] for row in rows], color="C2", ls=ls, label=f"Altenkirch, Eq. (6), α = {a}")
    ax.loglog([m["d"] for m in marks], [m["Q_gas"] for m in marks], "C3o", ms=5,
              label="Table I scales (Eq. 25)")
    ax.set_xlabel("particle diameter d (m)   [D0 = 16 d]")
    ax.set_ylabel("discharge rate Q (kg/s)")
    ax.set_title("Discharge rate against particle size (theory curves of Fig. 6)")
    ax.set_ylim(1e-11, 1e5)
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend(fontsize=8.5, loc="upper left")
    fig.tight_layout()
    p6 = os.path.join(out, "fig6_theory.png")
    fig.savefig(p6, dpi=150)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    st = [row["stokes_number"] for row in rows]
    ax.semilogx(st, [row["Q_beverloo"] / row["Q_gas"] for row in rows], "k-", lw=2,
                label="Eq. (14) / Eq. (25)")
    ax.axvline(10.0, color="grey", ls="--", label="St = 10")
    ax.set_yscale("log")
    ax.set_xlabel("Stokes number St = τ_η / τ_i")
    ax.set_ylabel("Q (no gas) / Q (gas)")
    ax.set_title("Inertial to viscous transition (theory curve of Fig. 7)")
    ax.grid(alpha=0.3, which="both", lw=0.5)
    ax.legend()
    fig.tight_layout()
    p7 = os.path.join(out, "fig7_theory.png")
    fig.savefig(p7, dpi=150)
    plt.close(fig)
    return p6, p7


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config", nargs="?", help="configuration file passed to hopperflow")
    ap.add_argument("--hopperflow", default="build/hopperflow", help="the hopperflow program")
    ap.add_argument("--out", default="figures", help="output folder")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    paths = [fig3(args.hopperflow, args.out), *fig6_7(args.hopperflow, args.out, args.config)]
    for p in paths:
        print("wrote", p)


if __name__ == "__main__":
    main()
