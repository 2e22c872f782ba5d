"""Draw docs/baseline_curves.png from the shipped value networks' training records.

    .venv/bin/python scripts/plot_baseline_curves.py [MODELS_DIR] [OUT_PNG]
"""

from __future__ import annotations

import sys
from pathlib import Path

from solonav.eval.training_plots import load_records, training_curves

models = Path(sys.argv[1] if len(sys.argv) > 1 else "solonav/data/models/baselines")
out = sys.argv[2] if len(sys.argv) > 2 else "docs/baseline_curves.png"
names = {"SARL": "sarl", "LSTM-RL": "lstm_rl", "CADRL": "cadrl", "SARL, robot visible": "sarl_visible",
         "LSTM-RL, robot visible": "lstm_rl_visible", "CADRL, robot visible": "cadrl_visible"}
records = load_records({label: models / f"{kind}.json" for label, kind in names.items()
                        if (models / f"{kind}.json").is_file()})
print(training_curves(records, out))
