#!/usr/bin/env bash
# The evidence sweep of issue 15: Hopper-v5, backbone vs backbone+prodvi (prior #1, the paper's 7M x 5
# epochs, alpha 0.5), seeds 42,99,123,520,668, learning_starts 25k, evaluation every 5k over 10 episodes,
# width 450, run from a git worktree pinned at one revision (checkpoints stay there, outside the repo).
# Commands: results/lib/cell.sh. STEPS=100000 (stage 1, the default) or STEPS=250000 (stage 2: extends the finished
# runs from their checkpoints). All ten runs reached 250k on 2026-12-24.
REV=c50e310f9f4c2ecd3725a7268e8e72f45d44e7d1  # the revision every run of this sweep runs under
CELL=hopper_250k
WT_NAME=hopper_wt
TASK=Hopper-v5
DEFAULT_STEPS=100000
DEFAULT_VARIANTS=backbone,backbone+prodvi
DEFAULT_SEEDS=42,99,123,520,668
SWEEP_ARGS="--algo td3 --learning-starts 25000 --eval-freq 5000 --eval-episodes 10"
. "$(dirname "$0")/../lib/cell.sh"
cell_main "$@"
