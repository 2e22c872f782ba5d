#!/usr/bin/env bash
# Demonstrations on CrowdNav *test* cases (seeds 1000+), which no shipped model was trained on: every scripted
# demonstrator on the first N cases, robot visible. Rank them whole with `solonav eval-irl --split all`.
#   bash scripts/collect_test_demos.sh [OUT_DIR] [CASES]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/irltest}
cases=${2:-200}
bin=${SOLONAV:-.venv/bin/solonav}
for demonstrator in careful normal timid hurried reckless sf_polite sf_pushy noisy; do
  "$bin" demos collect --demonstrator "$demonstrator" --scenario circle_crossing --split test \
    --episodes "$cases" --out "$out/demos" --quiet --workers 2
done
"$bin" demos info "$out/demos"
