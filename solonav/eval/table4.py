"""Table IV: every method in the real recorded crowds of ETH/UCY (``solonav benchmark --table4``).

The rows come from :func:`solonav.eval.benchmark.run_benchmark` (one group per scene, setting and method, cached and
resumable like Table II's); this module only writes them: one Markdown table per scene and setting, and one CSV.
"""

from __future__ import annotations

from pathlib import Path

from solonav.eval.tables import Column, write_grouped_tables

TABLE4 = (Column("success_rate", "success [95% CI]"), Column("collision_rate", "collision with people [95% CI]"),
          Column("timeout_rate", "timeout"), Column("nav_time", "time (s)", 2), Column("path_length", "path (m)", 2),
          Column("invasion_rate", "invasion/m (ours)", 4), Column("svcr", "SVCR", 4),
          Column("discomfort_freq", "discomfort"), Column("min_separation", "min gap (m)", 2),
          Column("plan_ms", "plan ms/step", 2))
TABLE4_COLUMNS = tuple(c.key for c in TABLE4)
_CROWDS = {"invisible": "pure replay: the recorded people never react to the robot",
           "visible": "the people follow their recorded routes by the social force and avoid the robot"}
_PREAMBLE = (
    "# Table IV: real recorded crowds (ETH/UCY)\n\n"
    "Each scene's recorded people replayed as the crowd (solonav.sim.replay), the robot crossing the region "
    "walked in a busy window of the recording. Rates over all episodes with 95 % Wilson intervals; "
    "collision = the episode ended touching a recorded person; time and path over successful episodes; "
    "invasion = entries into the people's social circles per metre (the circles from the density of the "
    "other people present); SVCR = people's sudden velocity changes in the robot's local grid per metre "
    "(in pure replay these are the recording's own, not caused by the robot); discomfort = steps closer "
    "than 0.2 m / all steps; min gap = mean over episodes of the smallest robot-person gap.\n")


def write_table4(rows: list[dict], out: Path, split: str = "test") -> tuple[Path, Path]:
    """Table IV as Markdown (``out/table4.md``, one table per scene and setting, in the order of the rows) and CSV
    (``out/table4.csv``); returns both paths."""
    return write_grouped_tables(
        rows, out, "table4", _PREAMBLE, TABLE4,
        lambda scenario, setting, r: f"{scenario}, {_CROWDS.get(setting, setting)} ({r['episodes']} {split} cases)")


__all__ = ["TABLE4_COLUMNS", "write_table4"]
