"""The planner node against a real roscore, as plain rospy clients see it: the issue's acceptance (drive to a goal
on a free scan, no forward motion into a wall 0.35 m ahead, zero velocity within 1 s of /scan stopping), bad input
held at zero with a named warning, and a model that does not load."""

from __future__ import annotations

import pytest

from tests.ros.conftest import wait_for


@pytest.fixture(scope="module")
def planner(ros):
    proc = ros.start("planner", "ros", "planner")  # every parameter at its default
    wait_for(lambda: "model loaded" in ros.log(proc) or proc.poll() is not None, 60, "the planner to start")
    assert proc.poll() is None, ros.log(proc)
    return proc


def test_drives_to_a_goal_stops_at_a_wall_and_when_the_scan_stops(ros, planner):
    seen = ros.client("planner_acceptance.py")
    assert len(seen["free_vx"]) >= 10  # a command for every scan
    assert min(seen["free_vx"]) > 0.5, seen["free_vx"]  # toward the goal 4 m ahead (v_pref 1 m/s)
    assert max(abs(v) for v in seen["free_vy"]) < 0.05
    assert seen["wall_count"] >= 10
    assert max(seen["wall_vx"]) <= 1e-9, seen["wall_vx"]  # never forward into the wall
    assert seen["after_stop"] and all(c == [0.0, 0.0, 0.0] for c in seen["after_stop"])
    assert seen["zero_after_s"] is not None and seen["zero_after_s"] < 1.0, seen["zero_after_s"]
    assert {"moving", "stale"} <= set(seen["states"])
    assert ros.log(planner).count("Traceback") == 0


def test_bad_input_is_named_and_holds_the_robot_still(ros, planner):
    seen = ros.client("bad_inputs.py")
    for kind in ("nan_ranges", "empty_scan", "length_mismatch", "out_of_range", "nan_person", "unknown_frame_goal"):
        cmds = seen[kind]["cmds"]
        assert cmds, f"{kind}: no command at all (the watchdog must keep sending zero)"
        assert all(c == [0.0, 0.0, 0.0] for c in cmds), (kind, cmds)
    assert min(c[0] for c in seen["recovered"]["cmds"]) > 0.5, seen["recovered"]  # good input again: it drives
    log = ros.log(planner)
    for text in ("none of the scan's 360 ranges is usable", "scan has no ranges", "scan has 180 ranges but its angles",
                 "person 'ghost' has non-finite position", "in unknown frame 'elsewhere'"):
        assert text in log, text
    assert "Traceback" not in log and planner.poll() is None


def test_a_model_that_does_not_load_is_named_and_sends_zero(ros, planner, tmp_path):
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a model")
    proc = ros.start("broken", "ros", "planner", "__name:=broken_planner", f"_model:={broken}",
                     "/cmd_vel:=/broken/cmd_vel")
    wait_for(lambda: "does not load" in ros.log(proc), 60, "the broken planner's error")
    seen = ros.client("planner_acceptance.py", "/broken/cmd_vel", "/broken_planner/status")
    assert seen["free_vx"] and all(v == 0.0 for v in seen["free_vx"] + seen["wall_vx"])
    assert seen["states"] == ["error"]
    assert str(broken) in ros.log(proc) and proc.poll() is None
