#!/usr/bin/env bash
# Reproduce the shipped CADRL, LSTM-RL and SARL weights (CrowdNav's IL + RL on our simulator).
#   bash scripts/train_baselines.sh [OUT_DIR]
# CADRL and LSTM-RL: half CrowdNav's schedule (5000 RL episodes, epsilon over 2000) with CrowdNav's own loop, one
# episode at a time (--sequential), one thread each, the two in parallel: about 25 min (CADRL) and 55 + 27 min
# (LSTM-RL, 3000 more RL episodes at epsilon 0.1) with the machine shared. SARL: CrowdNav's full schedule (IL 3000,
# RL 10000, epsilon 0.5 -> 0.1 over 4000, target update every 50) with the fast trainer (two rollout workers,
# rounds of 10 episodes, compiled SGD), after the others: about 1.5-2 h on the 2 cores (docs/baselines.md).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-solonav/data/models/baselines}
mkdir -p "$out/lstm_rl5000"
run() { .venv/bin/solonav baselines train "$@"; }
half=(--il-episodes 3000 --rl-episodes 5000 --epsilon-decay 2000 --evaluation-interval 500 --sequential)
run cadrl "${half[@]}" --out "$out/cadrl.pt" > "$out/cadrl.log" 2>&1 &
run lstm_rl "${half[@]}" --out "$out/lstm_rl5000/lstm_rl.pt" > "$out/lstm_rl.log" 2>&1 &
wait
run lstm_rl --continue-from "$out/lstm_rl5000/lstm_rl.pt" --rl-episodes 3000 --epsilon-start 0.1 --epsilon-decay 1 \
  --evaluation-interval 500 --sequential --out "$out/lstm_rl.pt" >> "$out/lstm_rl.log" 2>&1
rm -r "$out/lstm_rl5000"
run sarl --il-episodes 3000 --rl-episodes 10000 --epsilon-decay 4000 --evaluation-interval 500 --workers 2 \
  --threads 1 --episodes-per-round 10 --out "$out/sarl.pt" > "$out/sarl.log" 2>&1
.venv/bin/python scripts/plot_baseline_curves.py "$out" docs/baseline_curves.png
tail -n 3 "$out"/*.log
