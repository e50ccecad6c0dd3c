#!/bin/bash
# tetstream on a Slurm array: task I of N refines shard I/N of the job's
# work units into the dataset directory $DATASET (docs/cluster.md).
#   sbatch --array=0-3 --export=ALL,INPUT=big.tets,DATASET=big_dataset,REFINE_OPTIONS="--min-length 0.001" refine_array.sbatch
# A task preempted, requeued, timed out (SIGTERM) or killed resumes when it
# runs again: its finished parts are kept.
#SBATCH --job-name=tetstream-refine
#SBATCH --requeue
#SBATCH --cpus-per-task=1
#SBATCH --output=refine-%A_%a.log
#SBATCH --open-mode=append
set -euo pipefail
# exec: Slurm's SIGTERM at the time limit reaches tetstream itself.
exec tetstream refine "$INPUT" -o "$DATASET" --shard auto --threads "${SLURM_CPUS_PER_TASK:-0}" ${REFINE_OPTIONS:-}
