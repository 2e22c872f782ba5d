"""Property: whatever --config file and arguments `solonav eval/render/features` get, the command runs or exits 2
with one line on stderr naming the bad input; never a traceback (issue 17)."""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
from pathlib import Path

from hypothesis import event, given, settings
from hypothesis import strategies as st

from solonav.cli.main import main

# Numbers in every YAML spelling (PyYAML reads 1e-6, 25e-2 and '1_000' as strings), and what is not a number.
NUMBERS = ["1e-6", "25e-2", ".5", "0.3", "2", "0x10", "'1_000'", "1_000", "'0.5'", "1e3"]
WRONG = ["abc", "true", "null", ".nan", ".inf", "-.inf", "[1, 2]", "{a: 1}", "''", "-1", "0"]


def pick(good: list[str], bad: list[str]) -> st.SearchStrategy[str]:
    """Mostly a good value, so that many examples run an episode, else a bad one."""
    return st.sampled_from(good * 3 + bad)


# Fields whose value sets the work of an episode get numbers that keep it short (a 1e-6 s step or a robot at
# 1e-6 m/s would run for ever, as asked), and every wrong kind.
FIELDS = {
    "time_step": pick(["25e-2", ".25", "'0.5'", "5e-1"], WRONG),
    "time_limit": pick(["6", "8e0", "'10'"], ["1", "0.5", *WRONG]),
    "discomfort_dist": pick(NUMBERS, WRONG),
    "robot.radius": pick(["25e-2", ".3", "'0.2'"], WRONG),
    "robot.v_pref": pick(["1", "5e-1", "'1.0'", "0x1"], WRONG),
    "robot.visible": pick(["true", "false", "yes"], ["1", "abc", "[true]"]),
    "robot.kinematics": pick(["holonomic", "unicycle"], ["wheels", "3", "[a]"]),
    "robot.max_angular_speed": pick(["1.7", ".inf", "'inf'", "2"], WRONG),
    "humans.policy": pick(["orca", "social_force"], ["teleport", "1"]),
    "humans.orca.max_neighbors": pick(["10", "1e1", "0x10", "'1_000'"], ["2.5", "-3", *WRONG]),
    "humans.orca.neighbor_dist": pick(NUMBERS, WRONG),
    "humans.orca.safety_space": pick(NUMBERS, WRONG),
    "humans.social_force.max_substep": pick(["0.1", "5e-2", "'1e-1'"], WRONG),
    "lidar.beams": pick(["360", "0x10", "1e2", "'1_000'"], ["10.5", *WRONG]),
    "lidar.range_min": pick(["1e-6", "5e-2", "'0.1'", "0"], WRONG),
    "lidar.range_max": pick(["10", "5e0", "'20'", "1e3"], WRONG),
    "lidar.noise_std": pick(NUMBERS, WRONG),
    "tracker.range": pick(NUMBERS, WRONG),
    "tracker.dropout_prob": pick(["0", "25e-2", ".5", "1e-6"], WRONG),
    "wheels": st.just("4"),  # an unknown field
}
SECTIONS = ["robot", "humans", "humans.orca", "lidar", "tracker"]
SECTION_VALUES = ["5", "[1, 2]", "abc", "null", "{}"]


def _yaml(entries: dict[str, str], sections: dict[str, str]) -> str:
    """YAML text of dotted keys with literal value spellings; a section given a scalar replaces its fields."""
    tree: dict = {}
    for key, value in [*entries.items(), *sections.items()]:
        *parents, leaf = key.split(".")
        node = tree
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                break
        else:
            node[leaf] = value

    def lines(node: dict, indent: int) -> list[str]:
        out = []
        for k, v in node.items():
            out += [f"{' ' * indent}{k}:", *lines(v, indent + 2)] if isinstance(v, dict) and v else \
                [f"{' ' * indent}{k}: {v if not isinstance(v, dict) else '{}'}"]
        return out

    return "\n".join(lines(tree, 0)) + "\n"


configs = st.builds(_yaml, st.dictionaries(st.sampled_from(sorted(FIELDS)), st.just(""), max_size=4).flatmap(
    lambda keys: st.fixed_dictionaries({k: FIELDS[k] for k in keys})),
    st.just({}) | st.just({}) | st.dictionaries(st.sampled_from(SECTIONS), st.sampled_from(SECTION_VALUES),
                                                min_size=1, max_size=1))

episode_options = st.fixed_dictionaries({}, optional={
    "--policy": st.sampled_from(["straight", "orca"]),
    "--scenario": st.sampled_from(["circle_crossing", "square_crossing"]),
    "--split": st.sampled_from(["val", "test", "train"]),
    "--humans": pick(["0", "2", "5"], ["-1"]),
    "--safety-space": pick(["0.1"], ["-0.1", "nan"]),
    "--kinematics": st.sampled_from(["holonomic", "unicycle"]),
    "--human-policy": st.sampled_from(["orca", "social_force"]),
    "--time-limit": pick(["8", "6"], ["1", "-1", "nan", "inf"]),
})


@st.composite
def commands(draw) -> tuple[list[str], dict[str, str] | None]:
    """An argument list (``{tmp}`` stands for a fresh folder) and the config text, if any."""
    command = draw(st.sampled_from(["eval", "render", "features"]))
    argv = [command]
    options = draw(episode_options)
    options.setdefault("--policy", "straight")
    options.setdefault("--time-limit", "8")  # short episodes unless the draw asks otherwise
    if command == "eval":
        options.update({"--episodes": "1", "--workers": draw(pick(["1"], ["0", "-3"])),
                        "--start": draw(pick(["0", "99"], ["-1", "499", "500"]))})
    else:
        options["--index"] = draw(pick(["0", "3"], ["-1", "100000"]))
        options["--out"] = draw(pick(["{tmp}/out.png", "{tmp}/new/out.svg"], ["{tmp}/file.png/x.png", "{tmp}/out.txt",
                                                                              "{tmp}"]))
        if command == "render":
            options["--gif"] = draw(st.sampled_from([None, None, None, "{tmp}/out.gif", "{tmp}/out.avi"]))
        else:
            options.update({"--time": draw(pick(["0", "0.5"], ["-1"])), "--rows": draw(pick(["5", "9"], ["0", "-2"])),
                            "--resolution": draw(pick(["0.2"], ["0", "nan"]))})
    for flag, value in options.items():
        if value is not None:
            argv += [flag, value]
    if draw(st.booleans()) and "--visible" not in argv:
        argv.append("--visible")
    config = draw(st.one_of(st.none(), configs))
    return argv, config


def _names(argv: list[str], config: str | None) -> set[str]:
    """What an error line may name: the flags given (and the library's names for them), the config's keys."""
    aliases = {"--humans": "human_num", "--start": "case index", "--index": "case index", "--time-limit": "time_limit",
               "--split": "case index", "--rows": "grid", "--resolution": "grid", "--safety-space": "safety_space"}
    names = set()
    for arg in argv:
        if arg.startswith("--"):
            names |= {arg, arg[2:].replace("-", "_"), aliases.get(arg, arg)}
    for line in (config or "").splitlines():
        names.add(line.strip().split(":")[0])
    names.discard("--config")
    return names


@settings(max_examples=40, deadline=None)
@given(commands())
def test_every_command_line_runs_or_is_one_line_naming_the_bad_input(case):
    argv, config = case
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "file.png").write_bytes(b"")
        argv = [a.replace("{tmp}", tmp) for a in argv]
        if config is not None:
            (Path(tmp) / "world.yaml").write_text(config)
            argv += ["--config", str(Path(tmp) / "world.yaml")]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    err = err.getvalue()
    event(f"{argv[0]} exit {code}")
    context = f"argv={argv}\nconfig:\n{config}\nstderr:\n{err}"
    if code == 0:
        assert "Traceback" not in err, context
        return
    assert code == 2, context
    assert err.startswith(f"solonav {argv[0]}: error: ") and err.count("\n") == 1, context
    assert any(re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", err) for name in _names(argv, config)), context
