#!/usr/bin/env python3
"""The scaling model of the DEM's slab decomposition (docs/architecture.md, "Scaling model").

A step on R ranks costs the slowest rank
    T(R) = t_p (n + w_g g)                       compute: its particles and its ghosts' pairs
         + m alpha + g B / beta                  the forward exchange: m messages, g ghosts
         + alpha_r ceil(log2 R)                  the step's one MPI_Allreduce
         + T_build / steps_per_build             a build's all-to-all exchanges, amortised
with, for slabs of a bed of lambda particles per particle diameter of height,
    n = N / R,  h = n / lambda (slab height, d),  g = 2 lambda r_c (ghosts: within r_c of
    either face, from ceil(r_c / h) ranks on each side, so m = 2 ceil(r_c / h)).
The measured inputs are the defaults (this machine, docs/architecture.md); the network figures
are typical of InfiniBand EDR between nodes. Prints the weak scaling at a fixed number of
particles a rank and the strong scaling of one case (default: the paper case).
"""
import argparse
import math


def step_time(N, R, a):
    n = N / R
    h = n / a.lam
    g = 0.0 if R == 1 else (1.0 if R == 2 else 2.0) * a.lam * a.rc
    m = 0 if R == 1 else (1 if R == 2 else 2) * math.ceil(a.rc / h)
    comp = a.tp * (n + a.wg * g)
    comm = m * a.alpha + g * a.bytes / a.beta + (a.alpha_r * math.ceil(math.log2(R)) if R > 1 else 0.0)
    # a build: the all-to-all of counts (R ints) and data, amortised over the list's life
    build = (a.alpha * R + g * 160.0 / a.beta) / a.steps_per_build if R > 1 else 0.0
    return comp, comm + build, g, h, m


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--particles", type=float, default=195000.0, help="particles of the strong-scaling case (paper case)")
    p.add_argument("--lam", type=float, default=2030.0, help="particles per d of bed height (paper case: 195000 over 96 d)")
    p.add_argument("--per-rank", type=float, default=20000.0, help="particles a rank, weak scaling")
    p.add_argument("--rc", type=float, default=1.1, help="ghost cutoff 2 r_max + skin, in d (skin 0.1 d)")
    p.add_argument("--tp", type=float, default=1.0 / 1.2e7, help="s per particle-step on one core (bench dem)")
    p.add_argument("--wg", type=float, default=0.5, help="work of a ghost against an own particle (its pairs with own ones)")
    p.add_argument("--bytes", type=float, default=120.0, help="bytes a ghost a step (15 doubles)")
    p.add_argument("--alpha", type=float, default=3e-6, help="s a message (latency)")
    p.add_argument("--alpha-r", type=float, default=3e-6, help="s a round of the allreduce")
    p.add_argument("--beta", type=float, default=1e10, help="bytes/s a rank")
    p.add_argument("--steps-per-build", type=float, default=20.0)
    p.add_argument("--ranks", default="1,2,4,8,16,32,64,128,256,512,1024")
    a = p.parse_args()
    ranks = [int(x) for x in a.ranks.split(",")]
    print(f"weak scaling, {a.per_rank:.0f} particles a rank (lambda = {a.lam:.0f}/d, r_c = {a.rc} d):")
    print("| ranks | ghosts a rank | step (ms) | communication share | efficiency |")
    print("|---|---|---|---|---|")
    t1 = sum(step_time(a.per_rank, 1, a)[:2])
    for R in ranks:
        comp, comm, g, h, m = step_time(a.per_rank * R, R, a)
        t = comp + comm
        print(f"| {R} | {g:.0f} | {1e3 * t:.3f} | {100 * comm / t:.1f} % | {t1 / t:.2f} |")
    print()
    print(f"strong scaling, {a.particles:.0f} particles:")
    print("| ranks | particles a rank | slab (d) | ghosts a rank | messages a step | step (ms) | communication share | speed-up |")
    print("|---|---|---|---|---|---|---|---|")
    t1 = sum(step_time(a.particles, 1, a)[:2])
    for R in ranks:
        comp, comm, g, h, m = step_time(a.particles, R, a)
        t = comp + comm
        print(f"| {R} | {a.particles / R:.0f} | {h:.2f} | {g:.0f} | {m} | {1e3 * t:.3f} | {100 * comm / t:.1f} % | {t1 / t:.1f} |")


if __name__ == "__main__":
    main()
