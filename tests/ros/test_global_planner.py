"""The map server and the Voronoi global planner through a real master: the office map on /map, goals on
/goals ordered as ``solonav navigate`` orders them, the first leg's path on /plan; and the whole launch file."""

from __future__ import annotations

import json
import subprocess
import time

import numpy as np
import pytest
import yaml

from solonav.planning.map_files import load_map
from solonav.planning.office import example_map_path
from tests.ros.conftest import wait_for

START = (2.0, 7.0)
GOALS = [(17.5, 5.0), (3.75, 11.35), (10.5, 1.0)]  # solonav navigate's defaults


def test_goals_are_ordered_and_planned_on_the_served_map(ros):
    from solonav.planning.global_planner import VoronoiPlanner

    server = ros.start("map_server", "ros", "map-server", str(example_map_path()))
    planner = ros.start("global_planner", "ros", "global-planner")
    wait_for(lambda: "on /map" in ros.log(server), 60, "the map server")
    seen = ros.client("goals_probe.py", ",".join(map(str, START)), *(",".join(map(str, g)) for g in GOALS))
    voronoi = VoronoiPlanner(load_map(example_map_path()), 0.3)
    order, _ = voronoi.order_goals(START, GOALS)
    path = voronoi.plan(START, GOALS[order[0]])
    assert seen["status"]["order"] == [int(i) for i in order]
    assert seen["status"]["state"] == "leg" and seen["status"]["leg"] == 0
    assert seen["frame"] == "map"
    assert np.allclose(seen["first"], START) and np.allclose(seen["last"], GOALS[order[0]])
    assert seen["points"] == len(path.waypoints)
    assert seen["status"]["length"] == pytest.approx(path.length, abs=1e-3)
    assert "Traceback" not in ros.log(planner)
    for proc in (server, planner):
        ros.stop(proc)


@pytest.mark.slow
def test_the_launch_file_runs_the_stack_through_all_three_office_goals(ros, tmp_path):
    picture = ros.start("picture", "ros", "picture", "--out", str(tmp_path / "ros.png"), "--wait", "120")
    time.sleep(3)  # listening before the stack starts, so every topic is seen while the robot moves
    launch = ros.start("launch", "ros", "launch", "speed:=100")  # lock-step, as fast as the planner answers
    deadline = time.monotonic() + 240
    state = {}
    while time.monotonic() < deadline and state.get("state") != "done":
        run = subprocess.run(["rostopic", "echo", "-n", "1", "/solonav_global_planner/status"], env=ros.env,
                             capture_output=True, text=True, timeout=30)
        if run.returncode == 0 and "data:" in run.stdout:
            state = json.loads(yaml.safe_load(run.stdout.split("\n---")[0])["data"])
        time.sleep(1)
    log = ros.log(launch)
    ros.stop(launch)
    assert state.get("state") == "done", (state, log[-3000:])
    assert state["order"] == [1, 2, 0]  # as `solonav navigate` visits them
    assert "Traceback" not in log
    picture.wait(60)
    assert "(8 of 8 topics; missing: none)" in ros.log(picture), ros.log(picture)  # the RViz outputs too
    assert (tmp_path / "ros.png").stat().st_size > 10_000
