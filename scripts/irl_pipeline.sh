#!/usr/bin/env bash
# The T-DIRL vs DIRL pipeline: demonstrations of uneven quality from every scripted demonstrator, SoLo T-DIRL
# (T-MEDIRL) and SoLo DIRL (MEDIRL) trained on the same data, and both measured on held-out pairs.
#   bash scripts/irl_pipeline.sh [OUT_DIR] [EPISODES_PER_DEMONSTRATOR] [SCENARIO] [CLOSED_LOOP_EPISODES]
# SCENARIO: circle_crossing (default, 5 ORCA people) or hall (the paper's PedSim-like training scene: social-force
# crowd, groups, a queue, pillars and tables). CLOSED_LOOP_EPISODES (default 100; 0 skips): both rewards then drive
# the SoLo planner on that many CrowdNav test cases of the scenario (never trained on), robot visible, for Table
# III's other column, the SVCR of the planner's own runs.
# Environment: TRAIN_ARGS, extra `solonav train` options for both models (e.g. "--rows 9 --resolution 0.3333333
# --lr 0.0001", the setting chosen on validation in docs/studies/irl_margin.md); HELD_OUT, a dataset recorded on cases never
# trained on (scripts/collect_test_demos.sh), also ranked whole by both models.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/irl}
episodes=${2:-60}
scenario=${3:-circle_crossing}
closed_loop=${4:-100}
bin=${SOLONAV:-.venv/bin/solonav}
bash scripts/collect_demos.sh "$out" "$episodes" "$scenario" train
read -r -a train_args <<< "${TRAIN_ARGS:-}"
"$bin" train --data "$out/demos" --out "$out/tdirl.pt" --quiet ${train_args[@]+"${train_args[@]}"}
"$bin" train --data "$out/demos" --out "$out/dirl.pt" --no-ranking --quiet ${train_args[@]+"${train_args[@]}"}
echo "SoLo T-DIRL (held-out test pairs):"
"$bin" eval-irl --model "$out/tdirl.pt" --data "$out/demos" --split test --json
echo "SoLo DIRL (held-out test pairs):"
"$bin" eval-irl --model "$out/dirl.pt" --data "$out/demos" --split test --json
echo "T-DIRL against DIRL (95 % intervals from a paired bootstrap over the test cases):"
"$bin" eval-irl --model "$out/tdirl.pt" --compare "$out/dirl.pt" --data "$out/demos" --split test
echo "The same, each reward at the constant level that ranks these pairs best (MEDIRL never sees the level):"
"$bin" eval-irl --model "$out/tdirl.pt" --compare "$out/dirl.pt" --data "$out/demos" --split test --best-level | tail -3
if [ -n "${HELD_OUT:-}" ]; then
  echo "T-DIRL against DIRL on every demonstration of $HELD_OUT (held out), at their own and their best levels:"
  "$bin" eval-irl --model "$out/tdirl.pt" --compare "$out/dirl.pt" --data "$HELD_OUT" --split all | tail -3
  "$bin" eval-irl --model "$out/tdirl.pt" --compare "$out/dirl.pt" --data "$HELD_OUT" --split all --best-level \
    | tail -3
fi
if [ "$closed_loop" -gt 0 ]; then
  for model in tdirl dirl; do
    echo "SoLo planner with $model.pt on $closed_loop visible $scenario test cases:"
    "$bin" eval --policy solo --model "$out/$model.pt" --scenario "$scenario" --split test --episodes "$closed_loop" \
      --visible | grep -E "^(success_rate|timeout_rate|nav_time|invasion_rate|svcr) "
  done
fi
