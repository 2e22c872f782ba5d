"""Published figures that our benchmark tables print beside ours (reference data, not results of this code).

- CrowdNav (Chen et al., "Crowd-Robot Interaction", ICRA 2019): its 500 circle-crossing test cases, holonomic
  robot, 5 humans; time is the mean over successful episodes. As listed in ``shared/data/README.md``.
- The SoLo T-DIRL paper: Table II (the visible setting on CrowdNav's circle crossing; its baseline rows are
  CrowdNav's visible-robot figures) and Table III (ranking accuracy and SVCR). The paper's invasion rates are
  filed as ``invasion_rate_authors``: its social circles count the robot in the density, as its feature layer
  does (docs/metrics.md).
"""

from __future__ import annotations

# (scenario, setting) -> method -> figures; None where not published.
CROWDNAV: dict[tuple[str, str], dict[str, dict[str, float | None]]] = {
    ("circle_crossing", "invisible"): {
        "ORCA": {"success_rate": 0.43, "collision_rate": 0.57, "nav_time": 10.86},
        "CADRL": {"success_rate": 0.78, "collision_rate": 0.22, "nav_time": 10.80},
        "LSTM-RL": {"success_rate": 0.95, "collision_rate": 0.03, "nav_time": 11.82},
        "SARL": {"success_rate": 0.99, "collision_rate": 0.01, "nav_time": 10.55},
    },
    ("circle_crossing", "visible"): {
        "ORCA": {"success_rate": 0.99, "collision_rate": 0.00, "nav_time": 12.29},
        "CADRL": {"success_rate": 0.94, "collision_rate": 0.03, "nav_time": 10.82},
        "LSTM-RL": {"success_rate": 0.98, "collision_rate": 0.02, "nav_time": 11.29},
        "SARL": {"success_rate": 1.00, "collision_rate": 0.00, "nav_time": 10.5},
    },
}

PAPER_TABLE_II: dict[tuple[str, str], dict[str, dict[str, float | None]]] = {
    ("circle_crossing", "visible"): {
        "SoLo T-DIRL": {"success_rate": 1.00, "nav_time": 10.41, "invasion_rate_authors": 0.0112},
        "SARL": {"success_rate": 1.00, "nav_time": 10.58, "invasion_rate_authors": 0.0235},
        "CADRL": {"success_rate": 0.94, "nav_time": 10.82, "invasion_rate_authors": 0.1202},
        "LSTM-RL": {"success_rate": 0.98, "nav_time": 11.29, "invasion_rate_authors": 0.0627},
    },
}

PAPER_TABLE_III: dict[str, dict[str, float | None]] = {
    "SoLo T-DIRL": {"accuracy": 0.606, "svcr": 0.2538},
    "SoLo DIRL": {"accuracy": 0.388, "svcr": 0.2968},
    "Human": {"accuracy": None, "svcr": 0.2672},
}
