#!/bin/bash
# One gpfem-fenicsx run as a chain of Slurm jobs.
#
# Each job runs the case (the first job) or resumes it from its checkpoint (the next ones).
# Slurm sends SIGTERM to the tasks 5 minutes before the job's time limit (--signal); gpfem then
# ends at the next converged step, writes checkpoint.h5 and exits with 130, and this script
# submits the next job, which resumes.  A run that completes, fails or gives up ends the chain
# with its own exit code (docs/usage.md, "Exit codes").
#
#   CASE=strip_footing OUT=$SCRATCH/footing sbatch cluster/gpfem.slurm --set mesh.size_near=0.01
#
# Environment: CASE (a case name or script), OUT (the run folder), GPFEM (the command, default
# "gpfem"; "apptainer exec gpfem.sif gpfem" for the container, docs/cluster.md),
# CHECKPOINT_EVERY (steps, default 20), GPFEM_JOB_SCRIPT (this file, for the next job;
# default $SLURM_SUBMIT_DIR/cluster/gpfem.slurm).  Arguments: --set overrides of the first job.
#SBATCH --job-name=gpfem
#SBATCH --ntasks=8
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --signal=TERM@300
#SBATCH --output=%x-%j.out

set -u
CASE=${CASE:?set CASE to a case name or a case script}
OUT=${OUT:?set OUT to the run folder}
GPFEM=${GPFEM:-gpfem}
CHECKPOINT_EVERY=${CHECKPOINT_EVERY:-20}
JOB_SCRIPT=${GPFEM_JOB_SCRIPT:-${SLURM_SUBMIT_DIR:-.}/cluster/gpfem.slurm}
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg

if [ -f "$OUT/checkpoint.h5" ]; then
    echo "resuming $OUT from its checkpoint"
    srun $GPFEM resume "$OUT"
elif [ -e "$OUT/case.toml" ]; then
    echo "error: $OUT holds a run without a checkpoint: remove it or choose another OUT" >&2
    exit 2
else
    srun $GPFEM run "$CASE" --out "$OUT" --set "output.checkpoint_every=$CHECKPOINT_EVERY" "$@"
fi
status=$?
if [ "$status" -eq 130 ] && [ -f "$OUT/checkpoint.h5" ]; then
    echo "stopped at the time limit: submitting the next job to resume $OUT"
    sbatch --export=ALL,CASE="$CASE",OUT="$OUT" "$JOB_SCRIPT"
fi
exit "$status"
