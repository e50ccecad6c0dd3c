#!/bin/bash
# The step after a tetstream array (docs/cluster.md): submitted with
# --dependency=afterok:ARRAY_JOB, it runs when every shard has finished:
# the dataset's completeness, the conformity and coverage check against the
# input, and, if asked, one .tets file (MERGE=FILE.tets) and one .pvtu with
# a piece per part for ParaView (EXPORT=FILE.pvtu).
#SBATCH --job-name=tetstream-check
#SBATCH --output=check-%j.log
set -euo pipefail
tetstream info "$DATASET"
tetstream verify "$DATASET" --input "$INPUT"
if [ -n "${MERGE:-}" ]; then tetstream merge "$DATASET" -o "$MERGE"; fi
if [ -n "${EXPORT:-}" ]; then tetstream export "$DATASET" -o "$EXPORT"; fi
