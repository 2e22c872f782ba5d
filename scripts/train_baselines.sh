#!/usr/bin/env bash
# Reproduce the shipped CADRL, LSTM-RL and SARL weights (CrowdNav's IL + RL on our simulator), one process each.
# About 25 min (CADRL) to 1.5 h (SARL) of one core each; run on a machine with 3 free cores to overlap them.
#   bash scripts/train_baselines.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-solonav/data/models/baselines}
mkdir -p "$out"
for kind in cadrl lstm_rl sarl; do
  .venv/bin/python -m solonav.baselines.crowdnav_rl "$kind" --il-episodes 3000 --rl-episodes 5000 \
    --epsilon-decay 2000 --evaluation-interval 500 --out "$out/$kind.pt" > "$out/$kind.log" 2>&1 &
done
wait
tail -n 3 "$out"/*.log
