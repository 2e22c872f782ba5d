#!/usr/bin/env bash
# Reproduce the shipped CADRL, LSTM-RL and SARL weights (CrowdNav's IL + RL on our simulator, its full schedule:
# IL 3000 episodes, RL epsilon 0.5 -> 0.1 over 4000, target update every 50; the fast trainer, rounds of 10).
#   bash scripts/train_baselines.sh [OUT_DIR]
# On the 2-core machine: CADRL and CADRL-visible together about 50 min; LSTM-RL about 2 h; SARL about 1.7 h.
# The shipped SARL was a 10000-episode run stopped after its validation at 6500 and continued for 3500 at epsilon
# 0.1, and the shipped LSTM-RL a run stopped after 5000 and continued for 5000 at epsilon 0.1 (docs/baselines.md);
# the episode counts below give the same weights, since nothing before a stop depends on the planned total.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-solonav/data/models/baselines}
run() { .venv/bin/solonav baselines train "$@"; }
full=(--il-episodes 3000 --rl-episodes 10000 --epsilon-decay 4000 --evaluation-interval 500 --threads 1
      --episodes-per-round 10)
mkdir -p "$out/lstm_rl5000" "$out/sarl6500"
run cadrl "${full[@]}" --workers 1 --out "$out/cadrl.pt" > "$out/cadrl.log" 2>&1 &
run cadrl "${full[@]}" --workers 1 --visible --out "$out/cadrl_visible.pt" > "$out/cadrl_visible.log" 2>&1 &
wait
run lstm_rl "${full[@]}" --rl-episodes 5000 --workers 2 --out "$out/lstm_rl5000/lstm_rl.pt" > "$out/lstm_rl.log" 2>&1
run lstm_rl --continue-from "$out/lstm_rl5000/lstm_rl.pt" --rl-episodes 5000 --epsilon-start 0.1 --epsilon-decay 1 \
  --evaluation-interval 500 --workers 1 --threads 1 --episodes-per-round 10 --out "$out/lstm_rl.pt" \
  >> "$out/lstm_rl.log" 2>&1
rm -r "$out/lstm_rl5000"
run sarl "${full[@]}" --rl-episodes 6500 --workers 2 --out "$out/sarl6500/sarl.pt" > "$out/sarl.log" 2>&1
run sarl --continue-from "$out/sarl6500/sarl.pt" --rl-episodes 3500 --epsilon-start 0.1 --epsilon-decay 1 \
  --evaluation-interval 500 --workers 1 --threads 1 --episodes-per-round 10 --out "$out/sarl.pt" >> "$out/sarl.log" 2>&1
rm -r "$out/sarl6500"
.venv/bin/python scripts/plot_baseline_curves.py "$out" docs/baseline_curves.png
tail -n 3 "$out"/*.log
