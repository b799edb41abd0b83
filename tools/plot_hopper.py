#!/usr/bin/python3
"""Pictures of a hopper run folder (`hopperflow run ... --out DIR`).

    /usr/bin/python3 tools/plot_hopper.py DIR

Reads DIR/summary.json, DIR/timeseries.csv, DIR/profile.csv and DIR/slice.csv and writes
  DIR/discharge.png  discharged mass against time, the fitted steady window and its rate;
  DIR/profile.png    mean vertical velocity in the outlet plane against radius, with Eq. (13);
  DIR/slice.png      a thin central slice of the hopper, particles coloured by speed (Fig. 4).

File formats (SI units; written by src/cases/hopper.c):
  timeseries.csv  t, discharged_mass, rate, particles_in_hopper, bed_height
  profile.csv     r, r_over_RB, vz_mean, vz_stderr, samples, vz_eq13
  slice.csv       x, z, speed, diameter      (particles with |y| < d at one instant)
  summary.json    flow_rate, flow_rate_stderr, steady_start, steady_end, outlet_diameter,
                  hopper_diameter, fill_height, plane_depth, beverloo_C, Q_beverloo, ...
Needs Debian's python3-matplotlib (scripts/install-deps installs it).
"""
import csv
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle
except ImportError:
    sys.exit("plot_hopper.py: matplotlib is missing; run scripts/install-deps "
             "(Debian package python3-matplotlib) and call /usr/bin/python3")


def read_csv(path):
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def col(rows, key):
    return [r[key] for r in rows]


def plot_discharge(d, s, ts):
    t, m = col(ts, "t"), col(ts, "discharged_mass")
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(t, m, "k-", lw=1.5, label="mass through the measurement plane")
    t0, t1, q = s["steady_start"], s["steady_end"], s["flow_rate"]
    if t1 > t0:
        # the fitted line passes through the mean of the data inside the window
        inside = [(ti, mi) for ti, mi in zip(t, m) if t0 <= ti <= t1]
        if inside:
            tm = sum(p[0] for p in inside) / len(inside)
            mm = sum(p[1] for p in inside) / len(inside)
            ax.plot([t0, t1], [mm + q * (t0 - tm), mm + q * (t1 - tm)], "C3-", lw=2.5,
                    alpha=0.8,
                    label=f"steady: Q = {q:.4g} ± {s['flow_rate_stderr']:.2g} kg/s")
        ax.axvspan(t0, t1, color="C3", alpha=0.08, label="steady window")
    ax.set_xlabel("time since the orifice opened (s)")
    ax.set_ylabel("discharged mass (kg)")
    ax.set_title(f"Discharge, plane {s['plane_depth']:.3g} m below the outlet")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    fig.tight_layout()
    path = os.path.join(d, "discharge.png")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_profile(d, s, pr):
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    x = col(pr, "r_over_RB")
    ax.errorbar(x, [-v for v in col(pr, "vz_mean")], yerr=col(pr, "vz_stderr"), fmt="o",
                color="C0", ms=4, capsize=2, label="simulation, outlet plane")
    fine = [i / 200 for i in range(201)]
    g, RB = s.get("gravity", 9.8), s["beverloo_diameter"] / 2
    ax.plot(fine, [(2 * g) ** 0.5 * (RB * RB * (1 - r * r)) ** 0.25 for r in fine], "k-",
            label="free fall from the hemisphere, Eq. (13)")
    ax.set_xlabel(r"radius / $R_B$")
    ax.set_ylabel("downward velocity (m/s)")
    ax.set_title("Outlet velocity profile (steady window)")
    ax.set_xlim(0, max(1.05, max(x) + 0.05) if x else 1.05)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    fig.tight_layout()
    path = os.path.join(d, "profile.png")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_slice(d, s, sl):
    D, D0, H = s["hopper_diameter"], s["outlet_diameter"], s["fill_height"]
    fig, ax = plt.subplots(figsize=(5.0, 7.0))
    circles = [Circle((r["x"], r["z"]), r["diameter"] / 2) for r in sl]
    pc = PatchCollection(circles, cmap="viridis", linewidths=0)
    pc.set_array([r["speed"] for r in sl])
    ax.add_collection(pc)
    cb = fig.colorbar(pc, ax=ax, shrink=0.8)
    cb.set_label("speed (m/s)")
    lid = s.get("lid_height", 1.2 * H)
    wall = dict(color="0.2", lw=2.5)
    ax.plot([-D / 2, -D / 2], [0, lid], **wall)
    ax.plot([D / 2, D / 2], [0, lid], **wall)
    ax.plot([-D / 2, -D0 / 2], [0, 0], **wall)
    ax.plot([D0 / 2, D / 2], [0, 0], **wall)
    ax.plot([-D / 2, D / 2], [lid, lid], **wall)
    depth = s["plane_depth"]
    ax.axhline(-depth, color="C3", ls="--", lw=1, label="measurement plane")
    ax.set_aspect("equal")
    zmin = min([r["z"] for r in sl] + [-1.2 * depth])
    ax.set_xlim(-0.6 * D, 0.6 * D)
    ax.set_ylim(zmin, lid * 1.03)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"Central slice |y| < d at t = {s.get('slice_time', float('nan')):.3g} s")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path = os.path.join(d, "slice.png")
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    out = [plot_discharge(d, s, read_csv(os.path.join(d, "timeseries.csv")))]
    if os.path.exists(os.path.join(d, "profile.csv")):
        out.append(plot_profile(d, s, read_csv(os.path.join(d, "profile.csv"))))
    if os.path.exists(os.path.join(d, "slice.csv")):
        out.append(plot_slice(d, s, read_csv(os.path.join(d, "slice.csv"))))
    for p in out:
        print("wrote", p)


if __name__ == "__main__":
    main()
