#!/usr/bin/env bash
# Every scripted demonstrator on the first N cases of one split of a scenario, robot visible, into OUT_DIR/demos;
# then the dataset's summary. Used by irl_pipeline.sh (training cases) and collect_test_demos.sh (test cases).
#   bash scripts/collect_demos.sh OUT_DIR CASES SCENARIO SPLIT
set -euo pipefail
cd "$(dirname "$0")/.."
out=$1
cases=$2
scenario=$3
split=$4
bin=${SOLONAV:-.venv/bin/solonav}
mkdir -p "$out"
for demonstrator in careful normal timid hurried reckless sf_polite sf_pushy noisy; do
  "$bin" demos collect --demonstrator "$demonstrator" --scenario "$scenario" --split "$split" \
    --episodes "$cases" --out "$out/demos" --quiet --workers 2
done
"$bin" demos info "$out/demos"
