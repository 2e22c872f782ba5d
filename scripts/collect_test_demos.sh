#!/usr/bin/env bash
# Demonstrations on *test* cases (seeds 1000+), which no shipped model was trained on: every scripted
# demonstrator on the first N cases, robot visible. Rank them whole with `solonav eval-irl --split all`.
#   bash scripts/collect_test_demos.sh [OUT_DIR] [CASES] [SCENARIO]
# SCENARIO: circle_crossing (default) or hall (the paper's PedSim-like training scene).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/irltest}
cases=${2:-200}
scenario=${3:-circle_crossing}
bash scripts/collect_demos.sh "$out" "$cases" "$scenario" test
