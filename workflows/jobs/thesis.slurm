#!/bin/bash
# Example SLURM job: the thesis scene (288 x 144 x 108 fluid cells, 288 x 144 x 14 particles)
# with the fluid on 64 MPI ranks, the solid process and the coupler on one node each share.
# The thesis ran 45500 steps in 96 h on 324 cores (about 31000 core-hours).
#SBATCH --job-name=erosim-thesis
#SBATCH --nodes=2
#SBATCH --ntasks=66
#SBATCH --time=48:00:00
#SBATCH --output=erosim-thesis-%j.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:?}"
ROOT=${EROSIM_ROOT:-$PWD}
RUN=${RUN:-$SCRATCH/erosim-thesis}
# First submission starts the run; resubmit with RESTART=--restart to continue from the latest
# checkpoint (every [coupling] checkpoint_every windows).
"$ROOT/workflows/run_coupled.sh" "$ROOT/workflows/scenes/thesis.toml" "$RUN" 64 ${RESTART:-}
