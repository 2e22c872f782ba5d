#!/usr/bin/env bash
# Reproduce the shipped CADRL, LSTM-RL and SARL weights (CrowdNav's IL + RL on our simulator), one process each,
# then 3000 more RL episodes for LSTM-RL (it was still improving at 5000). One thread each: about 25 min (CADRL),
# 55 + 27 min (LSTM-RL) and 75 min (SARL) of one core, measured with the three sharing 2 cores.
#   bash scripts/train_baselines.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-solonav/data/models/baselines}
mkdir -p "$out/lstm_rl5000"
run() { .venv/bin/solonav baselines train "$@"; }
for kind in cadrl lstm_rl sarl; do
  dest="$out/$kind.pt"
  [ "$kind" = lstm_rl ] && dest="$out/lstm_rl5000/lstm_rl.pt"
  run "$kind" --il-episodes 3000 --rl-episodes 5000 --epsilon-decay 2000 --evaluation-interval 500 \
    --out "$dest" > "$out/$kind.log" 2>&1 &
done
wait
run lstm_rl --continue-from "$out/lstm_rl5000/lstm_rl.pt" --rl-episodes 3000 --epsilon-start 0.1 --epsilon-decay 1 \
  --evaluation-interval 500 --out "$out/lstm_rl.pt" >> "$out/lstm_rl.log" 2>&1
rm -r "$out/lstm_rl5000"
tail -n 3 "$out"/*.log
