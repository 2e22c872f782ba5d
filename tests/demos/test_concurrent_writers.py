"""Several writers of one demonstration dataset: real concurrent processes lose nothing, and a writer killed with
kill -9 at any point leaves a dataset that loads, with every listed episode's file whole."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from solonav.demos.collect import dataset_info, episode_id, settings_tag
from solonav.sim.recording import MANIFEST, DemoDataset, load_episode
from tests.sim.test_recording import straight_record


def _collect(out: Path, demonstrator: str, start: int, episodes: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "solonav.cli.main", "demos", "collect", "--demonstrator",
                             demonstrator, "--episodes", str(episodes), "--start", str(start), "--split", "val",
                             "--out", str(out), "--quiet", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _listed(out: Path) -> set[str]:
    return {e["episode_id"] for e in DemoDataset.open(out).entries} if (out / MANIFEST).exists() else set()


def _check_whole(out: Path) -> DemoDataset:
    """The dataset loads, every listed file loads and matches its digest, and every episode file is whole."""
    dataset = DemoDataset.open(out)
    assert len(dataset.episodes()) == len(dataset.entries) and not dataset.problems
    for path in out.glob("[!.]*.npz"):  # listed or not (a killed writer's last), no visible file is half-written
        load_episode(path)
    return dataset


def test_three_concurrent_collects_into_one_folder_list_every_episode(tmp_path, capsys):
    out = tmp_path / "ds"
    writers = {(d, start): _collect(out, d, start, 5) for d, start in (("normal", 0), ("careful", 30), ("timid", 60))}
    for process in writers.values():
        assert process.wait(timeout=120) == 0, process.stderr.read().decode()
    expected = {episode_id(d, "circle_crossing", "val", start + i) for d, start in writers for i in range(5)}
    assert len(expected) == 15  # the writers' ids are distinct: (demonstrator, case) never collide
    assert _listed(out) == expected
    assert {p.stem for p in out.glob("[!.]*.npz")} == expected
    _check_whole(out)
    info = dataset_info(out, stats=False)
    assert info["episodes"] == 15 and info["demonstrators"] == {"careful": 5, "normal": 5, "timid": 5}
    from solonav.cli.main import main as solonav_main

    assert solonav_main(["demos", "info", str(out)]) == 0
    assert "ds: 15 episodes" in capsys.readouterr().out


def test_concurrent_collects_of_one_demonstrator_with_other_settings_keep_both(tmp_path):
    """Same demonstrator, same cases, other settings: other episodes, so other ids (none replaces another)."""
    out = tmp_path / "ds"
    runs = [_collect(out, "normal", 0, 4), _collect(out, "normal", 0, 4, "--humans", "10"),
            _collect(out, "normal", 0, 4, "--seed", "3"), _collect(out, "normal", 2, 4)]  # the last overlaps the first
    for process in runs:
        assert process.wait(timeout=120) == 0, process.stderr.read().decode()
    tags = ["", settings_tag("circle_crossing", options=(("human_num", 10),)), settings_tag("circle_crossing", seed=3)]
    assert len(set(tags)) == 3
    expected = {episode_id("normal", "circle_crossing", "val", i, tag) for tag in tags for i in range(4)}
    expected |= {episode_id("normal", "circle_crossing", "val", i) for i in (4, 5)}
    assert _listed(out) == expected  # 14: cases 2 and 3 of the default settings were written twice, identically
    records = {r.episode_id: r for r in _check_whole(out).episodes()}
    people = {tag: records[episode_id("normal", "circle_crossing", "val", 0, tag)].human_pos.shape[1] for tag in tags}
    assert people == {tags[0]: 5, tags[1]: 10, tags[2]: 5}


def test_settings_tag_is_empty_for_the_defaults_and_names_every_other_setting():
    import dataclasses

    from solonav.sim.world import scenario_world_config

    assert settings_tag("circle_crossing") == "" and settings_tag("hall") == ""
    world = scenario_world_config("circle_crossing")
    visible = dataclasses.replace(world, robot=dataclasses.replace(world.robot, visible=True))
    assert settings_tag("circle_crossing", config=visible) == ""  # the defaults, spelt out
    others = [settings_tag("circle_crossing", seed=1), settings_tag("circle_crossing", overrides=(("speed", 0.8),)),
              settings_tag("circle_crossing", options=(("human_num", 10),)), settings_tag("circle_crossing",
              config=dataclasses.replace(visible, time_limit=40.0)), settings_tag("circle_crossing", known_map=False),
              settings_tag("circle_crossing", split_seed=2)]
    assert all(len(tag) == 8 for tag in others) and len(set(others)) == len(others)
    assert settings_tag("circle_crossing", seed=1) == others[0]  # stable


def test_a_collect_killed_mid_run_loses_nothing_of_its_neighbour(tmp_path):
    out = tmp_path / "ds"
    survivor = _collect(out, "normal", 0, 6)
    victim = _collect(out, "careful", 50, 40)
    deadline = time.monotonic() + 120
    while not any(i.startswith("careful") for i in _listed(out)) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # somewhere inside the next episode or its write
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)
    assert survivor.wait(timeout=120) == 0, survivor.stderr.read().decode()
    listed = _listed(out)
    assert {episode_id("normal", "circle_crossing", "val", i) for i in range(6)} <= listed
    assert any(i.startswith("careful") for i in listed)
    _check_whole(out)


# A writer that kills itself (SIGKILL) just before its N-th fsync or rename: inside an episode's write (its
# temporary file complete but not yet in place), between the episode and the manifest, inside the manifest's
# write, or just after.
_SUICIDAL_WRITER = textwrap.dedent("""
    import os, signal, sys
    from solonav.sim.recording import DemoDataset
    from tests.sim.test_recording import straight_record

    calls = [0]
    def deadly(real):
        def call(*args, **kwargs):
            calls[0] += 1
            if calls[0] == int(sys.argv[2]):
                os.kill(os.getpid(), signal.SIGKILL)
            return real(*args, **kwargs)
        return call
    os.fsync, os.replace = deadly(os.fsync), deadly(os.replace)
    dataset = DemoDataset.open(sys.argv[1], create=True)
    for k in range(2):
        dataset.add(straight_record(steps=12 + k, episode_id=f"new{k}"), "val")
""")


@pytest.mark.parametrize("moment", range(1, 9))  # 2 episodes x (fsync, rename) x (episode file, manifest)
def test_a_writer_killed_at_any_point_leaves_the_dataset_valid(tmp_path, moment):
    out = tmp_path / "ds"
    dataset = DemoDataset.open(out, create=True)
    for k in range(2):
        dataset.add(straight_record(episode_id=f"old{k}"), "train")
    writer = subprocess.run([sys.executable, "-c", _SUICIDAL_WRITER, str(out), str(moment)],
                            cwd=Path(__file__).resolve().parents[2], capture_output=True)
    assert writer.returncode == -signal.SIGKILL, writer.stderr.decode()
    listed = _listed(out)
    assert {"old0", "old1"} <= listed and listed <= {"old0", "old1", "new0", "new1"}
    assert len(listed) == 2 + (moment - 1) // 4  # an episode is listed once its manifest is in place
    _check_whole(out)
    # The next writer is not blocked by the dead one's lock and clears what its killed write left behind.
    DemoDataset.open(out).add(straight_record(episode_id="after"), "test")
    assert _listed(out) == listed | {"after"}
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".manifest.lock"]
    assert os.path.getsize(out / ".manifest.lock") == 0
    _check_whole(out)
