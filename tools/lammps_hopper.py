#!/usr/bin/env python3
"""Discharge a hopperflow hopper's bed in LAMMPS, the same case in another code (issue 20).

    hopperflow run [CASE] --bed BED/bed.chk --set run.max_steps=1 --out START
    hopperflow run [CASE] --bed BED/bed.chk --out RUN
    tools/lammps_hopper.py START RUN [--lmp lmp] [--keep]

START holds the bed at the opening (final.csv after one discharge step, and summary.json with
the geometry, the law and the step); RUN is hopperflow's own discharge from the same bed,
whose steady window (steady_start, steady_end) and flow rate the script compares with.

LAMMPS (Debian's `lammps`, the GRANULAR package) gets the same spheres with the same
positions, velocities and spins, gravity and time step, the linear law as tools/lammps_bench.py
sets it (pair gran/hooke/history, k_t = 2/7 k_n, gamma_n = C_n / m* with hopperflow's
C_n = 2 zeta sqrt(k_n m*), gamma_t = gamma_n, friction mu; m* = m/2 between spheres, m at a
wall), and the walls as regions with fix wall/gran/region: the cylinder above the cone's top
(region cylinder, open ends) and, for a conical hopper, the cone from the outlet up (region
cone, open ends). There is no plug (the bed is at the opening) and no flat base (a flat-based
hopper needs the orifice's plate, which LAMMPS's regions do not have: the script handles
conical hoppers only). Particles are deleted below the measuring plane (fix evaporate every
10 steps), and the mass through the plane is (N0 - N(t)) m.

The rate: the least-squares slope of the mass through the plane over RUN's steady window, with
its standard error from the spread of the slopes of 8 equal batches of that window (their
standard deviation over sqrt(8)); the same for hopperflow's own timeseries.csv, beside RUN's
flow_rate. Never fails on the comparison; exit 2 on bad input.

Differences that remain (docs/validation.md): LAMMPS's dashpot uses the mid-step velocities
and its tangential spring is a displacement (hopperflow's stores a force); its contact with a
region's open edge (the cone's rim) is LAMMPS's own.
"""
import argparse
import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lammps_bench import linear_law  # noqa: E402  (the same law as the packing's bench)


def fail(msg):
    print("error: " + msg, file=sys.stderr)
    sys.exit(2)


def load(d, name):
    p = os.path.join(d, name)
    try:
        if name.endswith(".json"):
            with open(p) as f:
                return json.load(f)
        with open(p) as f:
            return list(csv.DictReader(f))
    except (OSError, ValueError) as e:
        fail("%s: %s" % (p, e))


def slope_with_error(t, m, t0, t1, batches=8):
    """Least-squares slope of m(t) on [t0, t1] and the standard error from batch slopes."""
    pts = [(a, b) for a, b in zip(t, m) if t0 <= a <= t1]
    if len(pts) < 4 * batches:
        return float("nan"), float("nan")

    def fit(p):
        n = len(p)
        mt = sum(a for a, _ in p) / n
        mm = sum(b for _, b in p) / n
        sxx = sum((a - mt) ** 2 for a, _ in p)
        return sum((a - mt) * (b - mm) for a, b in p) / sxx

    q = fit(pts)
    k = len(pts) // batches
    qs = [fit(pts[i * k:(i + 1) * k]) for i in range(batches)]
    mean = sum(qs) / batches
    sd = math.sqrt(sum((x - mean) ** 2 for x in qs) / (batches - 1))
    return q, sd / math.sqrt(batches)


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("start", help="hopperflow's run folder of the bed at the opening")
    ap.add_argument("run", help="hopperflow's run folder of the discharge from the same bed")
    ap.add_argument("--lmp", default="lmp", help="the LAMMPS executable (default lmp)")
    ap.add_argument("--keep", action="store_true", help="keep START/lammps/")
    a = ap.parse_args()
    s = load(a.start, "summary.json")
    r = load(a.run, "summary.json")
    rows = load(a.start, "final.csv")
    theta = s.get("cone_half_angle", 90)
    if theta >= 90:
        fail("%s: a flat-based hopper (cone_half_angle 90): LAMMPS's regions have no plate "
             "with an orifice; this script compares conical hoppers" % a.start)
    if s.get("gas"):
        fail("%s: a run in gas; the comparison is in vacuum" % a.start)
    for k in ("flow_rate", "steady_start", "steady_end"):
        if r.get(k) is None:
            fail("%s: no %s (the run found no steady window)" % (a.run, k))
    if not rows:
        fail("%s/final.csv: no particles" % a.start)
    d, rho = s["particle_diameter"], s["particle_density"]
    m = rho * math.pi * d ** 3 / 6.0
    D0, D, lid = s["outlet_diameter"], s["hopper_diameter"], s["lid_height"]
    zc = 0.5 * (D - D0) / math.tan(math.radians(theta))
    kn = s["stiffness"]
    law, wlaw = linear_law(kn, 2.0 / 7.0 * kn, m, s["restitution"], s["friction"])
    dt, g = s["dt"], s["gravity"]
    plane = -s["plane_depth"]
    t_end = r["steady_end"] * 1.02
    steps = int(math.ceil(t_end / dt))
    every = max(1, int(round(s["sample_interval"] / dt)))
    work = os.path.join(a.start, "lammps")
    os.makedirs(work, exist_ok=True)
    R = 0.5 * D
    with open(os.path.join(work, "data.bed"), "w") as f:
        f.write("hopperflow bed at the opening (tools/lammps_hopper.py)\n\n%d atoms\n1 atom types\n\n"
                % len(rows))
        f.write("%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n%.17g %.17g zlo zhi\n"
                % (-R - d, R + d, -R - d, R + d, plane - 4 * d, lid + 4 * d))
        f.write("\nAtoms # sphere\n\n")
        for n, p in enumerate(rows, 1):
            f.write("%d 1 %.17g %.17g %s %s %s\n" % (n, d, rho, p["x"], p["y"], p["z"]))
        f.write("\nVelocities\n\n")
        for n, p in enumerate(rows, 1):
            f.write("%d %s %s %s %s %s %s\n" % (n, p["vx"], p["vy"], p["vz"], p["wx"], p["wy"],
                                              p["wz"]))
    with open(os.path.join(work, "in.hopper"), "w") as f:
        f.write("""# a hopperflow bed discharged in LAMMPS (tools/lammps_hopper.py)
units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
read_data data.bed
pair_style gran/hooke/history %(law)s
pair_coeff * *
neighbor %(skin).17g bin
neigh_modify delay 0 every 1 check yes
timestep %(dt).17g
fix integrate all nve/sphere
fix gravity all gravity %(g).17g vector 0 0 -1
region cyl cylinder z 0 0 %(R).17g %(zc).17g %(lid).17g side in open 1 open 2 units box
region cone cone z 0 0 %(R0).17g %(R).17g 0 %(zc).17g side in open 1 open 2 units box
fix wcyl all wall/gran/region hooke/history %(wlaw)s region cyl
fix wcone all wall/gran/region hooke/history %(wlaw)s region cone
region below block INF INF INF INF INF %(plane).17g units box
fix out all evaporate 10 1000000 below 4711
thermo_style custom step time atoms
thermo_modify norm no format float %%.12g
thermo %(every)d
run %(steps)d
""" % {"law": law, "wlaw": wlaw, "skin": 0.1 * d, "dt": dt, "g": g, "R": R, "R0": 0.5 * D0,
       "zc": zc, "lid": lid, "plane": plane, "every": every, "steps": steps})
    lmp = shutil.which(a.lmp)
    if not lmp:
        fail("%s: not found (apt-get install lammps)" % a.lmp)
    print("LAMMPS: %d spheres, %d steps of %.4g s (to %.3g s), cone %g degrees; running..."
          % (len(rows), steps, dt, t_end, theta), flush=True)
    with open(os.path.join(work, "log.txt"), "w") as log:
        rc = subprocess.call([lmp, "-in", "in.hopper", "-log", "none"], cwd=work, stdout=log,
                             stderr=subprocess.STDOUT)
    if rc:
        fail("LAMMPS failed (status %d): see %s" % (rc, os.path.join(work, "log.txt")))
    t, n = [], []
    with open(os.path.join(work, "log.txt")) as f:
        head = False
        for line in f:
            w = line.split()
            if w[:3] == ["Step", "Time", "Atoms"]:
                head = True
                continue
            if head and len(w) == 3:
                try:
                    t.append(float(w[1]))
                    n.append(int(w[2]))
                except ValueError:
                    head = False
    if not t:
        fail("no thermo output in %s" % os.path.join(work, "log.txt"))
    n0 = len(rows)
    mass = [(n0 - k) * m for k in n]
    t0, t1 = r["steady_start"], r["steady_end"]
    q_l, e_l = slope_with_error(t, mass, t0, t1)
    ts = load(a.run, "timeseries.csv")
    q_h, e_h = slope_with_error([float(x["t"]) for x in ts],
                                [float(x["discharged_mass"]) for x in ts], t0, t1)
    diff = (q_l - r["flow_rate"]) / math.hypot(e_l, r["flow_rate_stderr"])
    print("window %.3g to %.3g s (hopperflow's steady window)" % (t0, t1))
    print("hopperflow  Q = %.5g +- %.2g kg/s (its stop rule); %.5g +- %.2g by this script's fit"
          % (r["flow_rate"], r["flow_rate_stderr"], q_h, e_h))
    print("LAMMPS      Q = %.5g +- %.2g kg/s: %.3f times hopperflow's, %.1f combined errors"
          % (q_l, e_l, q_l / r["flow_rate"], diff))
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
