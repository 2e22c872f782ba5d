"""scripts/study_checkpoints.py: every snapshot of a training, in episode order, on the cases asked for."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from solonav.baselines.crowdnav_train import RLConfig
from solonav.baselines.training import Parallel, train_baseline

ROOT = Path(__file__).resolve().parents[2]


def test_each_snapshot_is_one_row_with_its_own_validation(tmp_path):
    out = tmp_path / "cadrl.pt"
    rl = RLConfig(episodes=4, train_batches=2, evaluation_interval=2, validation_cases=2)
    _, record, _ = train_baseline("cadrl", out, il_episodes=3, il_epochs=1, rl=rl,
                                  parallel=Parallel(workers=0, episodes_per_round=2), snapshots=True)
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "study_checkpoints.py"), str(out), "--split", "val",
                           "--episodes", "2", "--workers", "1", "--from-episode", "2"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = re.findall(r"^\| (\d+) \| (\d\.\d\d) / ", proc.stdout, flags=re.M)
    own = {e["episode"]: e["success"] for e in record["reinforcement_learning"]["evaluations"]}
    assert [int(e) for e, _ in rows] == [2, 4]  # --from-episode 2 leaves episode 0 out
    assert all(float(s) == own[int(e)] for e, s in rows)
    missing = subprocess.run([sys.executable, str(ROOT / "scripts" / "study_checkpoints.py"), str(tmp_path / "x.pt")],
                             capture_output=True, text=True, cwd=ROOT)
    assert missing.returncode != 0 and "no snapshots x_epN.pt" in missing.stderr
