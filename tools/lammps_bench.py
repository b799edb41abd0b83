#!/usr/bin/env python3
"""Time the packing of `hopperflow bench dem --save DIR` in LAMMPS, the same case in another code.

    hopperflow bench dem --threads 1 --save DIR
    tools/lammps_bench.py DIR [--steps N] [--settle N] [--np P] [--export] [--lmp lmp] [--keep]

Reads DIR/bench.json and DIR/packing.csv (the settled packing, just before hopperflow's timed
steps) and runs LAMMPS (Debian's `lammps` package: `lmp`, with the GRANULAR package) on it:
the same spheres with the same positions, velocities and spins, the same cylinder and flat
base (the bench's plugged orifice is a flat base), gravity, time step and Verlet skin
(`neighbor SKIN bin`, checked every step as hopperflow does), for the same number of steps.

The contact law is LAMMPS's linear one, pair gran/hooke/history with fix wall/gran
hooke/history: k_n, k_t = 2/7 k_n, friction mu, the dashpot gamma_n = C_n / m* with
hopperflow's C_n = 2 zeta sqrt(k_n m*) (m* = m/2 between equal spheres, m at a wall), and the
tangential dashpot gamma_t = gamma_n (hopperflow's default C_t = C_n). Differences that remain
(docs/physics.md has hopperflow's law): LAMMPS's dashpot uses the mid-step velocities only and
is explicit, its tangential spring is a displacement (hopperflow stores a force), and it
starts with no tangential history. Both time the same contacts (the script prints LAMMPS's
count of overlapping pairs before and after), so the figure compares the cost of a step.

--np P runs LAMMPS on P MPI ranks (mpirun; its domain split in space), to set beside
`hopperflow bench dem --threads P`.
--settle N runs N untimed steps in LAMMPS first (its own settling of the packing). --export
writes LAMMPS's state after the timed steps as DIR/lammps_state.csv (hopperflow's particle
format) and DIR/lammps_state.ini, a box case with the bench's law, time step and steps (a
base plane and open sides: the box case has no cylinder, and over a few hundred steps the
outer particles it no longer holds move by less than a micrometre), so that
`hopperflow run DIR/lammps_state.ini --threads 1 --out OUT` times the state that LAMMPS
timed, and OUT/summary.json has hopperflow's particle_steps_per_second for it.

Prints LAMMPS's particle-steps/s and its own time split. Writes DIR/lammps/ (data file,
input, log) and leaves it with --keep. Never fails on timing; exit 2 on bad input.
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys


def fail(msg):
    print("error: " + msg, file=sys.stderr)
    sys.exit(2)


def read_case(d):
    try:
        with open(os.path.join(d, "bench.json")) as f:
            cfg = json.load(f)
    except (OSError, ValueError) as e:
        fail("%s: %s (write it with hopperflow bench dem --save %s)"
             % (os.path.join(d, "bench.json"), e, d))
    path = os.path.join(d, "packing.csv")
    rows = []
    try:
        with open(path) as f:
            for r in csv.DictReader(f):
                rows.append(r)
    except OSError as e:
        fail("%s: %s" % (path, e))
    if not rows:
        fail("%s: no particles" % path)
    need = ["id", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "diameter", "density"]
    for k in need:
        if k not in rows[0]:
            fail("%s: column '%s' missing" % (path, k))
    return cfg, rows


def write_data(path, cfg, rows):
    top = max(float(r["z"]) for r in rows)
    R = cfg["cylinder_radius"]
    d = cfg["diameter"]
    # a fixed box around the cylinder and the bed (LAMMPS needs one; no particle leaves it)
    box = [(-R - d, R + d), (-R - d, R + d), (cfg["base_z"] - d, top + 20 * d)]
    with open(path, "w") as f:
        f.write("hopperflow bench dem packing\n\n%d atoms\n1 atom types\n\n" % len(rows))
        for (a, b), ax in zip(box, "xyz"):
            f.write("%.17g %.17g %slo %shi\n" % (a, b, ax, ax))
        f.write("\nAtoms # sphere\n\n")
        for n, r in enumerate(rows, 1):
            f.write("%d 1 %s %s %s %s %s\n" % (n, r["diameter"], r["density"], r["x"], r["y"],
                                              r["z"]))
        f.write("\nVelocities\n\n")
        for n, r in enumerate(rows, 1):
            f.write("%d %s %s %s %s %s %s\n" % (n, r["vx"], r["vy"], r["vz"], r["wx"], r["wy"],
                                              r["wz"]))


def linear_law(kn, kt, m, e, mu):
    """hopperflow's linear law as the coefficients of gran/hooke/history between two spheres
    of mass m and between a sphere and a wall: k_n, k_t, gamma_n = gamma_t = C_n / m* with
    C_n = 2 zeta sqrt(k_n m*) (m* = m/2 between spheres, m at a wall), mu."""
    zeta = 0.0 if e >= 1.0 else -math.log(e) / math.sqrt(math.pi ** 2 + math.log(e) ** 2)
    g_pair = 2.0 * zeta * math.sqrt(kn / (0.5 * m))
    g_wall = 2.0 * zeta * math.sqrt(kn / m)
    return ("%.17g %.17g %.17g %.17g %.17g 1" % (kn, kt, g_pair, g_pair, mu),
            "%.17g %.17g %.17g %.17g %.17g 1" % (kn, kt, g_wall, g_wall, mu))


def write_input(path, cfg, steps, settle, export, nprocs):
    d = cfg["diameter"]
    m = cfg["density"] * math.pi * d ** 3 / 6.0  # the bench's spheres are all alike
    law, wlaw = linear_law(cfg["kn"], cfg["kt"], m, cfg["restitution"], cfg["friction"])
    with open(path, "w") as f:
        f.write("""# hopperflow bench dem packing in LAMMPS (tools/lammps_bench.py)
units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
read_data data.packing
%(balance)spair_style gran/hooke/history %(law)s
pair_coeff * *
neighbor %(skin).17g bin
neigh_modify delay 0 every 1 check yes
timestep %(dt).17g
fix integrate all nve/sphere
fix gravity all gravity %(g).17g vector 0 0 -1
fix cylinder all wall/gran hooke/history %(wlaw)s zcylinder %(R).17g
fix base all wall/gran hooke/history %(wlaw)s zplane %(z0).17g NULL
compute contacts all contact/atom
compute mean_contacts all reduce ave c_contacts
compute rotation all erotate/sphere
thermo_style custom step ke c_rotation c_mean_contacts
thermo_modify norm no format float %%.10g
thermo %(steps)d
""" % {"law": law, "wlaw": wlaw, "skin": cfg["skin"], "dt": cfg["dt"], "g": cfg["gravity"],
       "R": cfg["cylinder_radius"], "z0": cfg["base_z"], "steps": steps,
       # the ranks' slabs cut where they hold equal numbers of particles (the box reaches
       # above the bed)
       "balance": "balance 1.0 shift xyz 20 1.0\n" if nprocs > 1 else ""})
        if settle:
            f.write("run %d\n" % settle)
        f.write("run %d\n" % steps)
        if export:
            f.write("write_dump all custom state.dump id x y z vx vy vz omegax omegay omegaz "
                    "diameter mass modify format float %.17g\n")


def export_state(work, d, cfg, steps):
    """LAMMPS's final state as DIR/lammps_state.csv and a box case that times it."""
    with open(os.path.join(work, "state.dump")) as f:
        lines = f.read().split("\n")
    head = [k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS")]
    if not head:
        fail("%s: no atoms in LAMMPS's dump" % os.path.join(work, "state.dump"))
    cols = lines[head[0]].split()[2:]
    ix = {c: k for k, c in enumerate(cols)}
    csv_path = os.path.join(d, "lammps_state.csv")
    with open(csv_path, "w") as f:
        f.write("x,y,z,vx,vy,vz,wx,wy,wz,diameter,density\n")
        for l in lines[head[0] + 1:]:
            t = l.split()
            if not t:
                continue
            dia, mass = float(t[ix["diameter"]]), float(t[ix["mass"]])
            vals = [t[ix[c]] for c in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay",
                                       "omegaz", "diameter")]
            f.write(",".join(vals) + ",%.17g\n" % (mass / (math.pi * dia ** 3 / 6.0)))
    R = cfg["cylinder_radius"]
    top = cfg["base_z"] + 100.0 * cfg["diameter"]
    with open(os.path.join(d, "lammps_state.ini"), "w") as f:
        f.write("""; LAMMPS's state after tools/lammps_bench.py, timed in hopperflow:
;   hopperflow run %(d)s/lammps_state.ini --threads 1 --out OUT
[case]
type = box
[box]
lo = %(lo).17g %(lo).17g %(z0).17g
hi = %(hi).17g %(hi).17g %(top).17g
walls = zlo
[particles]
file = lammps_state.csv
stiffness = %(kn).17g
tangential_stiffness = %(kt).17g
restitution = %(e).17g
friction = %(mu).17g
[run]
gravity = 0 0 %(g).17g
dt = %(dt).17g
duration = %(dur).17g
""" % {"d": d, "lo": -R - cfg["diameter"], "hi": R + cfg["diameter"], "z0": cfg["base_z"],
       "top": top, "kn": cfg["kn"], "kt": cfg["kt"], "e": cfg["restitution"],
       "mu": cfg["friction"], "g": -cfg["gravity"], "dt": cfg["dt"],
       "dur": steps * cfg["dt"]})
    print("LAMMPS's state written to %s and the box case %s/lammps_state.ini" % (csv_path, d))


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # quiet when piped into head
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", help="the directory of hopperflow bench dem --save DIR")
    ap.add_argument("--steps", type=int, help="steps to time (default: the bench's)")
    ap.add_argument("--lmp", default="lmp", help="the LAMMPS executable (default lmp)")
    ap.add_argument("--settle", type=int, default=0,
                    help="untimed LAMMPS steps before the timed ones (default 0)")
    ap.add_argument("--np", type=int, default=1,
                    help="MPI ranks (default 1: LAMMPS run directly, without mpirun)")
    ap.add_argument("--export", action="store_true",
                    help="write LAMMPS's final state and a box case that times it here")
    ap.add_argument("--keep", action="store_true", help="keep DIR/lammps/")
    a = ap.parse_args()
    cfg, rows = read_case(a.dir)
    steps = a.steps if a.steps is not None else int(cfg.get("steps", 500))
    if steps < 1:
        fail("--steps: %d, needs an integer >= 1" % steps)
    if a.settle < 0:
        fail("--settle: %d, needs an integer >= 0" % a.settle)
    if a.np < 1:
        fail("--np: %d, needs an integer >= 1" % a.np)
    launch = []
    if a.np > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            fail("--np %d: mpirun not found (apt-get install openmpi-bin)" % a.np)
        launch = [mpirun, "-np", str(a.np), "--oversubscribe"]
        if os.geteuid() == 0:
            launch.append("--allow-run-as-root")
    if shutil.which(a.lmp) is None:
        fail("%s: not found (apt-get install lammps)" % a.lmp)
    work = os.path.join(a.dir, "lammps")
    os.makedirs(work, exist_ok=True)
    write_data(os.path.join(work, "data.packing"), cfg, rows)
    write_input(os.path.join(work, "in.bench"), cfg, steps, a.settle, a.export, a.np)
    r = subprocess.run(launch + [a.lmp, "-in", "in.bench", "-log", "log.lammps", "-screen", "none"],
                       cwd=work, capture_output=True, text=True)
    try:
        with open(os.path.join(work, "log.lammps")) as f:
            log = f.read()
    except OSError:
        log = ""
    loops = re.findall(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    if r.returncode != 0 or not loops:
        sys.stderr.write(log[-3000:] + r.stderr[-2000:])
        print("error: LAMMPS failed (exit %d); its input and log are in %s"
              % (r.returncode, work), file=sys.stderr)
        sys.exit(1)
    loop, procs, nsteps, natoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2]), \
        int(loops[-1][3])
    ver = re.search(r"LAMMPS \(([^)]*)\)", log)
    log = log[log.rfind("Step "):]  # the timed run's thermo lines and time split
    thermo = re.findall(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$", log, re.M)
    ps = natoms * nsteps / loop
    print("lammps%s: %d particles, %d steps in %.3f s on %d proc%s: %.3g particle-steps/s, "
          "%.3g per core" % (" (" + ver.group(1) + ")" if ver else "", natoms, nsteps, loop,
                             procs, "" if procs == 1 else "s", ps, ps / procs))
    if len(thermo) >= 2:
        # contact/atom counts each pair at both particles: half of it per particle is the count
        # of the half list (hopperflow's "overlapping")
        print("overlapping pairs per particle: %.6g at the start, %.6g at the end"
              % (0.5 * float(thermo[0][3]), 0.5 * float(thermo[-1][3])))
        print("kinetic energy (translation + rotation): %.10g J at the start, %.10g J at the end"
              % (float(thermo[0][1]) + float(thermo[0][2]),
                 float(thermo[-1][1]) + float(thermo[-1][2])))
    split = re.findall(r"^(Pair|Neigh|Comm|Output|Modify|Other)\s*\|.*\|\s*([\d.]+)\s*$", log,
                       re.M)
    if split:
        names = {"Pair": "pairs", "Neigh": "neighbour search", "Comm": "communication",
                 "Output": "output", "Modify": "walls, gravity and integration",
                 "Other": "other"}
        print("time split: " + ", ".join("%s %s %%" % (names[k], v) for k, v in split))
    b = re.search(r"Neighbor list builds = (\d+)", log)
    if b:
        print("list builds: %s" % b.group(1))
    if a.export:
        export_state(work, a.dir, cfg, steps)
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
