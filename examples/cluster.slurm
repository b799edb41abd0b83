#!/bin/bash
# The paper case (examples/paper.ini, 195 000 particles) in vacuum on a Slurm cluster:
# 4 nodes x 8 MPI ranks x 4 OpenMP threads. The DEM is cut into slabs along the hopper's
# axis, one a rank; keep a slab at least twice the ghost cutoff (2.2 particle diameters):
# for this bed (2000 particles a diameter of height) that is at most about 40 ranks, and
# threads take the rest of the cores (README, "Running on a cluster").
#     sbatch examples/cluster.slurm
# Resume after the time limit or a failure (the checkpoint is written every
# output.checkpoint_interval of wall time, and on SIGUSR1, which Slurm sends 2 minutes before
# the end, --signal below; SIGTERM and SIGINT work too):
#     sbatch --export=ALL,RESTART=out/paper_vacuum/checkpoint.chk examples/cluster.slurm
# (on the same rank count: bitwise the run never stopped; on another: decomposed afresh).
#SBATCH --job-name=hopperflow-paper
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=8
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --signal=USR1@120
set -euo pipefail
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export OMP_PROC_BIND=close OMP_PLACES=cores
out=out/paper_vacuum
args=(run examples/paper.ini --threads "$OMP_NUM_THREADS" --out "$out")
[[ -n ${RESTART:-} ]] && args+=(--restart "$RESTART")
srun --cpu-bind=cores hopperflow "${args[@]}"
