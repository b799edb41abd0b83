#!/usr/bin/python3
"""A Markdown table of hopper runs, one row per run folder (`hopperflow run ... --out DIR`).

    /usr/bin/python3 tools/runs_table.py [--ref DIR] DIR...

Reads each DIR/summary.json and prints the flow rate with its standard error, C, the solid
fraction in the free-fall hemisphere, the largest overlap, the steps, the time step and the
wall time. With --ref, also the difference of each flow rate from the reference run's in
combined standard errors, (Q - Q_ref) / sqrt(e^2 + e_ref^2): the number to read when the
question is whether a change moved Q beyond its error. For D_B scans (runs that differ in
D0), it also prints the weighted least-squares slope of log Q against log D_B (5/2 expected)
when the runs have at least three outlet diameters. Only the standard library.
"""
import json
import math
import os
import sys

from results_table import fit_slope


def load(d):
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def main():
    args = sys.argv[1:]
    ref = None
    if len(args) >= 2 and args[0] == "--ref":
        ref = load(args[1])
        args = args[2:]
    if not args:
        sys.exit(__doc__)
    print("| run | D0/d | D/d | H/d | particles | Q (kg/s) | C | hemisphere solid fraction "
          "| largest overlap | dt (s) | steps fill + discharge | wall s |"
          + (" (Q - Q_ref) / sigma |" if ref else ""))
    print("|---" * (12 + (1 if ref else 0)) + "|")
    pts = []
    for d in args:
        try:
            s = load(d)
        except OSError:
            print(f"| {os.path.basename(d.rstrip('/'))} | (no summary.json) |")
            continue
        q, e = s.get("flow_rate"), s.get("flow_rate_stderr")
        dd = s["particle_diameter"]
        cells = [os.path.basename(d.rstrip("/")), f"{s['outlet_diameter'] / dd:.4g}",
                 f"{s['hopper_diameter'] / dd:.4g}", f"{s['fill_height'] / dd:.4g}",
                 f"{s['particles_initial']}"]
        if q is not None and e is not None:
            cells += [f"{q:.4g} ± {e:.2g}",
                      f"{s['beverloo_C']:.3f} ± {s['beverloo_C_stderr']:.3f}"]
            pts.append((s["beverloo_diameter"], q, e, s["outlet_diameter"]))
        else:
            cells += ["no steady window", "-"]
        cells += [f"{s['solid_fraction_hemisphere']:.4f}",
                  f"{100 * s['max_overlap_fraction']:.3f} %", f"{s['dt']:.3g}",
                  f"{s['steps_fill']} + {s['steps_discharge']}", f"{s['wall_seconds']:.0f}"]
        if ref:
            qr, er = ref.get("flow_rate"), ref.get("flow_rate_stderr")
            cells.append(f"{(q - qr) / math.hypot(e, er):+.2f}" if q and qr and e and er else "-")
        print("| " + " | ".join(cells) + " |")
    if len({p[3] for p in pts}) >= 3:
        b, be = fit_slope([math.log(p[0]) for p in pts], [math.log(p[1]) for p in pts],
                      [(p[1] / p[2]) ** 2 for p in pts])
        print(f"\nslope of log Q against log D_B = {b:.3f} ± {be:.3f} (5/2 expected) over "
              f"{len(pts)} runs")


if __name__ == "__main__":
    main()
