#!/usr/bin/env bash
# The evidence sweep of issue 33: Walker2d-v5, backbone vs backbone+prodvi (prior #1, the paper's 7M x 5 epochs,
# alpha 0.5), seeds 42,99,123,520,668, 250k steps, learning_starts 25k, evaluation every 5k over 10 episodes,
# width 450, run from a git worktree pinned at one revision (checkpoints stay there, outside the repository).
# The analysis was declared in PLAN.md, committed before the first run. Commands: results/lib/cell.sh.
REV=b55c591e7bda9d82fcc93ca932cadc3fe3c758b7  # the revision every run of this sweep runs under (PLAN.md's commit)
CELL=walker2d_250k
TASK=Walker2d-v5
DEFAULT_STEPS=250000
DEFAULT_VARIANTS=backbone,backbone+prodvi
DEFAULT_SEEDS=42,99,123,520,668
SWEEP_ARGS="--algo td3 --learning-starts 25000 --eval-freq 5000 --eval-episodes 10"
REPORT_ARGS="--budgets 100k,250k --window 10"  # PLAN.md's
. "$(dirname "$0")/../lib/cell.sh"
cell_main "$@"
