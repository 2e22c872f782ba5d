#!/usr/bin/env bash
# The T-DIRL vs DIRL comparison on the settings chosen on validation (docs/studies/irl_margin.md):
# 480 training demonstrations (60 circle-crossing cases x 8 demonstrators), both rewards on 9 x 9 cells of the
# paper's 3 m map with lr 1e-4, ranked on the pipeline's own test cases and on 1600 demonstrations of 200 CrowdNav
# test cases that no model trained on, then both planners. About 3 minutes on 2 cores.
#   bash scripts/irl_acceptance.sh [OUT_DIR] [TRAINING_CASES] [HELD_OUT_CASES]
# Uses .venv/bin/solonav (either README install), or the solonav that SOLONAV names.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/acceptance}
train_cases=${2:-60}
held_out_cases=${3:-200}
bash scripts/collect_test_demos.sh "$out/held_out" "$held_out_cases"
TRAIN_ARGS="--rows 9 --resolution 0.3333333 --lr 0.0001" HELD_OUT="$out/held_out/demos" \
  bash scripts/irl_pipeline.sh "$out" "$train_cases"
