#!/usr/bin/env bash
# Reproduce the shipped reward models: demonstrations from every scripted demonstrator, then SoLo T-DIRL and
# SoLo DIRL trained on them (scripts/irl_pipeline.sh), copied with their records into solonav/data/models/.
#   bash scripts/train_default_models.sh
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out/irl60
bash scripts/irl_pipeline.sh out/irl60 60 | tee out/irl60/pipeline.log
for name in tdirl dirl; do
  cp "out/irl60/$name.pt" "solonav/data/models/solo_$name.pt"
  cp "out/irl60/$name.json" "solonav/data/models/solo_$name.json"
  cp "out/irl60/$name.csv" "solonav/data/models/solo_$name.csv"
done
.venv/bin/solonav demos info out/irl60/demos --json > solonav/data/models/demonstrations.json
