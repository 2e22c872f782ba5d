"""Table IV: every method in the real recorded crowds of ETH/UCY (``solonav benchmark --table4``).

The rows come from :func:`solonav.eval.benchmark.run_benchmark` (one group per scene, setting and method, cached and
resumable like Table II's); this module only writes them: one Markdown table per scene and setting, and one CSV.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from solonav.utils.io import atomic_write_text

TABLE4_COLUMNS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "path_length", "invasion_rate",
                  "svcr", "discomfort_freq", "min_separation", "plan_ms")
_HEADINGS = ("success [95% CI]", "collision with people [95% CI]", "timeout", "time (s)", "path (m)",
             "invasion/m (ours)", "SVCR", "discomfort", "min gap (m)", "plan ms/step")
_CROWDS = {"invisible": "pure replay: the recorded people never react to the robot",
           "visible": "the people follow their recorded routes by the social force and avoid the robot"}


def _fmt(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def write_table4(rows: list[dict], out: Path, split: str = "test") -> tuple[Path, Path]:
    """Table IV as Markdown (``out/table4.md``, one table per scene and setting, in the order of the rows) and CSV
    (``out/table4.csv``); returns both paths."""
    md = io.StringIO()
    md.write("# Table IV: real recorded crowds (ETH/UCY)\n\n")
    md.write("Each scene's recorded people replayed as the crowd (solonav.sim.replay), the robot crossing the region "
             "walked in a busy window of the recording. Rates over all episodes with 95 % Wilson intervals; "
             "collision = the episode ended touching a recorded person; time and path over successful episodes; "
             "invasion = entries into the people's social circles per metre (the circles from the density of the "
             "other people present); SVCR = people's sudden velocity changes in the robot's local grid per metre "
             "(in pure replay these are the recording's own, not caused by the robot); discomfort = steps closer "
             "than 0.2 m / all steps; min gap = mean over episodes of the smallest robot-person gap.\n")
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["scenario", "setting", "method", "episodes", *TABLE4_COLUMNS, "success_ci_low",
                     "success_ci_high", "collision_ci_low", "collision_ci_high"])
    keys = list(dict.fromkeys((r["scenario"], r["setting"]) for r in rows))
    for scenario, setting in keys:
        group = [r for r in rows if (r["scenario"], r["setting"]) == (scenario, setting)]
        md.write(f"\n## {scenario}, {_CROWDS.get(setting, setting)} ({group[0]['episodes']} {split} cases)\n\n")
        md.write("| method | " + " | ".join(_HEADINGS) + " |\n")
        md.write("|---|" + "---|" * len(_HEADINGS) + "\n")
        for r in group:
            lo, hi = r["success_ci"]
            clo, chi = r["collision_ci"]
            cells = [f"{_fmt(r['success_rate'])} [{lo:.3f}, {hi:.3f}]", f"{_fmt(r['collision_rate'])} "
                     f"[{clo:.3f}, {chi:.3f}]", _fmt(r["timeout_rate"]), _fmt(r["nav_time"], 2),
                     _fmt(r["path_length"], 2), _fmt(r["invasion_rate"], 4), _fmt(r["svcr"], 4),
                     _fmt(r["discomfort_freq"]), _fmt(r["min_separation"], 2), _fmt(r["plan_ms"], 2)]
            md.write(f"| {r['label']} | " + " | ".join(cells) + " |\n")
            writer.writerow([scenario, setting, r["label"], r["episodes"], *[r[c] for c in TABLE4_COLUMNS],
                             lo, hi, clo, chi])
    md_path, csv_path = out / "table4.md", out / "table4.csv"
    atomic_write_text(md_path, md.getvalue())
    atomic_write_text(csv_path, buffer.getvalue())
    return md_path, csv_path


__all__ = ["TABLE4_COLUMNS", "write_table4"]
