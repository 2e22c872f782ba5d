"""scripts/study_handset_grid.py: a hand-set cost on any grid, with and without the check."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from solonav.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_on_the_papers_grid_it_is_the_shipped_hand_set_planner(capsys):
    """The shipped hand-set cost's weights (social -2) with the fifth layer weighted 0, on the 3 x 3 grid: the same
    plans, so the same figures as `solonav eval --policy solo-handset` with and without the check."""
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "study_handset_grid.py"), "--weights",
                           '{"social_distance": -2}', "--episodes", "3", "--workers", "1"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    row = proc.stdout.strip().splitlines()[-1]
    assert "3 x 3 of 1 m, 0 rows behind | visible" in row
    checked, unchecked = re.findall(r"\| ([^|]+ s [^|]+) ", row)[:2]
    figures = {}
    for flag in ((), ("--no-safety",)):
        assert main(["eval", "--policy", "solo-handset", "--split", "val", "--episodes", "3", "--visible",
                     "--workers", "1", "--json", *flag]) == 0
        figures[bool(flag)] = json.loads(capsys.readouterr().out)
    ours = figures[False]
    assert checked.split(" / ")[:2] == [f"{ours['success_rate']:.2f}", f"{ours['nav_time']:.2f} s"]
    assert checked.split(" / ")[-1].strip() == f"{ours['safety_override_rate']:.2f}"
    assert unchecked.split(" / ")[:2] == [f"{figures[True]['success_rate']:.2f}", f"{figures[True]['nav_time']:.2f} s"]
