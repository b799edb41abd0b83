/*
 * The particle-gas coupling with the particles split over MPI ranks and the gas the same on
 * every rank (hf_coupling_params.distributed; run under mpirun on 2 or more ranks; issue 17).
 * Every rank makes the same 400 random particles in the same random gas and keeps a share of
 * them; beside the distributed coupling, a coupling of all the particles on one rank runs in
 * the same process. Asserted:
 *   - the voidage equals the one-rank voidage to round-off (the solid volumes summed over the
 *     ranks in another order: 1e-14);
 *   - every-step forces: the force on the gas (f_explicit, beta) equals the one-rank force to
 *     1e-13 of its scale, and is bitwise the same on every rank;
 *   - momentum: the particles' drag summed over all ranks plus the force on the gas summed
 *     over the vertices is zero to 1e-13 of sum |F|;
 *   - the held state (gas.force_interval = 4) with particles moving between ranks every three
 *     steps (the records stay with the rank that evaluated them; an arrival is evaluated at
 *     once): every particle inside the gas box feels its drag at every step, and the drag
 *     impulse the particles received over 12 steps, summed over the ranks, is the impulse the
 *     gas receives to 1e-13;
 *   - the same state checkpointed on every rank and merged on one (a run resumed on another
 *     rank count, hf_coupling_load_merged): the gas receives the same impulse to 1e-13 (the
 *     held records' impulses handed to the vertices, the ranks' sums added).
 */
#include "cfd/cfd.h"
#include "coupling/coupling.h"
#include "dem/particles.h"
#include "io/checkpoint.h"
#include "par/par.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static int fails;
#define CHECK(cond, ...)                                                                   \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            fprintf(stderr, "rank %d: FAIL %s:%d: ", hf_par_rank(), __FILE__, __LINE__);   \
            fprintf(stderr, __VA_ARGS__);                                                  \
            fprintf(stderr, "\n");                                                         \
            fails++;                                                                       \
        }                                                                                  \
    } while (0)

/* The particles of all whose index k has (k + shift) % R == rank, in reversed order (so the
 * records of a hold are found through the ids, not the indices). */
static void share(const hf_particles *all, int shift, hf_particles *mine)
{
    const int R = hf_par_size(), r = hf_par_rank();
    hf_particles_free(mine);
    hf_particles_init(mine, 0);
    double *rec = malloc(hf_particles_record_len(all) * sizeof *rec);
    for (size_t k = all->n; k-- > 0;)
        if ((int)((k + (size_t)shift) % (size_t)R) == r) {
            hf_particles_pack(all, k, rec);
            hf_particles_unpack(mine, rec);
        }
    mine->next_id = all->next_id;
    free(rec);
}

/* Are the n values the same bits on every rank? */
static int same_everywhere(const double *v, size_t n)
{
    double s[2] = {0.0, 0.0};
    for (size_t q = 0; q < n; q++) {
        s[0] += v[q] * (double)(q % 7 + 1);
        s[1] += fabs(v[q]);
    }
    double lo[2] = {s[0], s[1]}, hi[2] = {s[0], s[1]};
    hf_par_min(lo, 2);
    hf_par_max(hi, 2);
    return lo[0] == hi[0] && lo[1] == hi[1];
}

/* sum over vertices of (beta u' + f_explicit) V_v T: the impulse the gas takes */
static void gas_side(const hf_coupling *c, const hf_cfd_grid *g, const double *u,
                     const double *fe, const double *be, double T, double out[3])
{
    out[0] = out[1] = out[2] = 0.0;
    for (int k = 0; k <= g->n[2]; k++)
        for (int j = 0; j <= g->n[1]; j++)
            for (int i = 0; i <= g->n[0]; i++) {
                const size_t v = hf_cfd_vertex_index(g, i, j, k);
                const double Vv = hf_coupling_vertex_volume(c, i, j, k);
                for (int q = 0; q < 3; q++) out[q] += (be[v] * u[3 * v + q] + fe[3 * v + q]) * Vv * T;
            }
}

int main(int argc, char **argv)
{
    hf_par_init(&argc, &argv);
    if (hf_par_size() < 2) {
        fprintf(stderr, "test_coupling_ranks: run under mpirun with 2 or more ranks\n");
        hf_par_finalize();
        return 77;
    }
    hf_cfd_grid g;
    const int n[3] = {6, 7, 5};
    const double h = 6.4e-3, lo[3] = {-0.1, 0.2, 0.05}, d0 = 2e-3, dt = 1e-4;
    if (hf_cfd_grid_init(&g, n, lo, h, NULL, NULL, NULL) != HF_OK)
        return 1;
    hf_gas_params gp;
    hf_gas_params_default(&gp);
    hf_gas *gas = NULL;
    if (hf_gas_init(&gas, &g, &gp) != HF_OK)
        return 1;
    const size_t nv = g.n_vertices, nc = g.n_cells, N = 400;
    double *u = malloc(3 * nv * sizeof(double));
    for (size_t q = 0; q < 3 * nv; q++)
        u[q] = 2.0 * (urand() - 0.5);
    hf_gas_set_velocity(gas, u);
    hf_gas_copy_velocity(gas, u);
    hf_particles all, mine;
    hf_particles_init(&all, 0);
    hf_particles_init(&mine, 0);
    for (size_t i = 0; i < N; i++) {
        double x[3], v[3], w[3];
        for (int k = 0; k < 3; k++) {
            /* a few outside the box: they feel no gas */
            x[k] = lo[k] + (1.04 * urand() - 0.02) * n[k] * h;
            v[k] = urand() - 0.5;
            w[k] = 100.0 * (urand() - 0.5);
        }
        hf_particles_add(&all, x, v, w, d0 * (0.8 + 0.4 * urand()), 2500.0, NULL);
    }
    double *fd = calloc(3 * N, sizeof(double)), *fr = calloc(3 * N, sizeof(double));
    double *fe = malloc(3 * nv * sizeof(double)), *be = malloc(nv * sizeof(double));
    double *fe1 = malloc(3 * nv * sizeof(double)), *be1 = malloc(nv * sizeof(double));
    double *eps = malloc(nc * sizeof(double)), *eps1 = malloc(nc * sizeof(double));

    /* every step (hold 1): voidage, forces, momentum */
    hf_coupling_params par;
    hf_coupling_params_default(&par);
    par.dt = dt;
    hf_coupling *cd = NULL, *c1 = NULL;
    par.distributed = 1;
    hf_coupling_init(&cd, &g, &par, NULL);
    par.distributed = 0;
    hf_coupling_init(&c1, &g, &par, NULL);
    hf_coupling_attach_gas(cd, gas);
    hf_coupling_attach_gas(c1, gas);
    share(&all, 0, &mine);
    hf_coupling_voidage(cd, &mine, eps);
    hf_coupling_voidage(c1, &all, eps1);
    double de = 0.0;
    for (size_t q = 0; q < nc; q++)
        de = fmax(de, fabs(eps[q] - eps1[q]));
    CHECK(de < 1e-14, "voidage differs from one rank's by %.2e", de);
    CHECK(same_everywhere(eps, nc), "the voidage differs between ranks");
    hf_coupling_particle_forces(cd, &mine, NULL, NULL, 0, fd, NULL, NULL);
    hf_coupling_particle_forces(c1, &all, NULL, NULL, 0, fr, NULL, NULL);
    hf_coupling_gas_forces(cd, fe, be);
    hf_coupling_gas_forces(c1, fe1, be1);
    double dfe = 0.0, sfe = 0.0, dbe = 0.0, sbe = 0.0;
    for (size_t q = 0; q < 3 * nv; q++) {
        dfe = fmax(dfe, fabs(fe[q] - fe1[q]));
        sfe = fmax(sfe, fabs(fe1[q]));
    }
    for (size_t q = 0; q < nv; q++) {
        dbe = fmax(dbe, fabs(be[q] - be1[q]));
        sbe = fmax(sbe, fabs(be1[q]));
    }
    CHECK(dfe <= 1e-13 * sfe && dbe <= 1e-13 * sbe,
          "force on the gas differs from one rank's: f_explicit %.2e, beta %.2e (relative)",
          dfe / sfe, dbe / sbe);
    CHECK(same_everywhere(fe, 3 * nv) && same_everywhere(be, nv),
          "the force on the gas differs between ranks");
    double sp[4] = {0.0, 0.0, 0.0, 0.0}, sg[3];
    for (size_t i = 0; i < mine.n; i++)
        for (int k = 0; k < 3; k++) {
            sp[k] += fd[3 * i + k];
            sp[3] += fabs(fd[3 * i + k]);
        }
    hf_par_sum(sp, 4);
    gas_side(cd, &g, u, fe, be, 1.0, sg);
    double err = 0.0;
    for (int k = 0; k < 3; k++)
        err = fmax(err, fabs(sp[k] - sg[k]));
    if (hf_par_rank() == 0)
        printf("every step on %d ranks: voidage %.1e, f_explicit %.1e, beta %.1e from one "
               "rank's; momentum %.2e of sum |F|\n",
               hf_par_size(), de, dfe / sfe, dbe / sbe, err / sp[3]);
    CHECK(err < 1e-13 * sp[3], "momentum: particles + gas = %.2e of sum |F|", err / sp[3]);
    hf_coupling_free(cd);
    hf_coupling_free(c1);

    /* held state, particles moving between ranks */
    hf_coupling_params_default(&par);
    par.dt = dt;
    par.hold = 4;
    par.pressure_gradient = 0; /* the hook's force is then the drag alone */
    par.distributed = 1;
    hf_coupling_init(&cd, &g, &par, NULL);
    hf_coupling_attach_gas(cd, gas);
    share(&all, 0, &mine);
    hf_coupling_voidage(cd, &mine, NULL);
    double J[4] = {0.0, 0.0, 0.0, 0.0}, T = 0.0;
    long dropped = 0;
    for (int step = 0; step < 12; step++) {
        if (step % 3 == 0 && step) {
            /* the velocities the particles had, then a new share */
            share(&all, step / 3, &mine);
        }
        memset(fd, 0, 3 * N * sizeof(double));
        const double wT = step ? dt : 0.5 * dt;
        hf_coupling_force_hook(cd, &mine, fd, NULL);
        T += wT;
        for (size_t i = 0; i < mine.n; i++) {
            const double *x = mine.x + 3 * i;
            int in = 1;
            for (int k = 0; k < 3; k++)
                in &= x[k] >= g.lo[k] && x[k] <= g.hi[k];
            const double f2 = fd[3 * i] * fd[3 * i] + fd[3 * i + 1] * fd[3 * i + 1] +
                              fd[3 * i + 2] * fd[3 * i + 2];
            dropped += in && !(f2 > 0.0);
            for (int k = 0; k < 3; k++) {
                J[k] += fd[3 * i + k] * wT;
                J[3] += fabs(fd[3 * i + k] * wT);
            }
        }
    }
    hf_par_sum(J, 4);
    hf_par_sum_long(&dropped, 1);
    CHECK(dropped == 0, "%ld particle-steps inside the gas box without drag", dropped);
    {
        /* every rank's coupling in an image, the images merged on rank 0 */
        hf_ckpt *ck = hf_ckpt_create();
        size_t bytes = 0;
        void *img = NULL;
        if (ck && hf_coupling_save(cd, ck) == HF_OK) img = hf_ckpt_serialize(ck, &bytes);
        hf_ckpt_free(ck);
        const int R = hf_par_size();
        unsigned char *blk = malloc(bytes + 8);
        const uint64_t len = bytes;
        memcpy(blk, &len, 8);
        if (bytes) memcpy(blk + 8, img, bytes);
        void *gathered = NULL;
        const size_t total = hf_par_gather_bytes(blk, bytes + 8, &gathered, 0);
        if (hf_par_rank() == 0) {
            hf_ckpt **imgs = calloc((size_t)R, sizeof *imgs);
            size_t at = 0;
            int okr = total != (size_t)-1;
            for (int r = 0; r < R && okr; r++) {
                uint64_t m;
                memcpy(&m, (unsigned char *)gathered + at, 8);
                okr = hf_ckpt_from_memory((unsigned char *)gathered + at + 8, m, "rank", &imgs[r],
                                          NULL) == HF_OK;
                at += 8 + m;
            }
            hf_coupling *cm = NULL;
            par.distributed = 0; /* one process holds it all */
            okr = okr && hf_coupling_init(&cm, &g, &par, NULL) == HF_OK;
            okr = okr && hf_coupling_load_merged(cm, (const hf_ckpt *const *)imgs, R, 1, NULL) ==
                             HF_OK;
            CHECK(okr, "merging the ranks' coupling images failed");
            if (okr) {
                hf_coupling_attach_gas(cm, gas);
                double fm[3];
                hf_coupling_gas_forces(cm, fe, be);
                gas_side(cm, &g, u, fe, be, T, fm);
                double em = 0.0;
                for (int k = 0; k < 3; k++)
                    em = fmax(em, fabs(J[k] - fm[k]));
                printf("merged on one rank from %d: impulse particles - gas %.2e of sum |J|\n",
                       R, em / J[3]);
                CHECK(em < 1e-13 * J[3], "merged: impulse particles - gas = %.2e of sum |J|",
                      em / J[3]);
            }
            hf_coupling_free(cm);
            for (int r = 0; r < R; r++)
                hf_ckpt_free(imgs[r]);
            free(imgs);
        }
        free(gathered);
        free(blk);
        free(img);
    }
    hf_coupling_gas_forces(cd, fe, be);
    gas_side(cd, &g, u, fe, be, T, sg);
    err = 0.0;
    for (int k = 0; k < 3; k++)
        err = fmax(err, fabs(J[k] - sg[k]));
    if (hf_par_rank() == 0)
        printf("held, moving between ranks: impulse particles - gas %.2e of sum |J|\n",
               err / J[3]);
    CHECK(err < 1e-13 * J[3], "held: impulse particles - gas = %.2e of sum |J|", err / J[3]);
    hf_coupling_free(cd);

    hf_particles_free(&all);
    hf_particles_free(&mine);
    hf_gas_free(gas);
    hf_cfd_grid_free(&g);
    free(u), free(fd), free(fr), free(fe), free(be), free(fe1), free(be1), free(eps), free(eps1);
    long bad = fails;
    hf_par_sum_long(&bad, 1);
    hf_par_finalize();
    return bad ? 1 : 0;
}
