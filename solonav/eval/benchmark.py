"""The paper's benchmark: every method on the same CrowdNav cases and seeds, Tables II and III and Figure 5.

A *group* is one (scenario, setting, method): its episodes go to ``<out>/episodes/<scenario>__<setting>__<method>
.jsonl``, one JSON line per finished episode, appended as it finishes (the first line is a header saying what
produced the file). An interrupted run keeps what it finished; running the same command again only runs the
missing episodes. A file whose header does not match the current method (other options, other model weights)
is refused by name, so stale results never mix with new ones.

Episodes run in worker processes (:func:`solonav.eval.runner.iter_episodes`) or, with ``ray_address``, as Ray
tasks on a local or remote Ray cluster (the optional ``[distributed]`` extra); the numbers do not depend on the
executor, because each episode is fully determined by its case and the method.

Settings are CrowdNav's: ``invisible`` (the humans ignore the robot; ORCA's safety space 0) and ``visible``
(they react to it; ORCA's safety space 0.15). Rates carry 95 % Wilson intervals.

Table IV (:mod:`solonav.eval.table4`): the same machinery on the recorded ETH/UCY scenes (``REPLAY_SCENARIOS``, their
own 100 test cases): ``invisible`` is the pure replay (``replay``: the recorded people never react), ``visible`` the
people following their recorded routes by the social force, avoiding the robot (``replay_social_force``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solonav.baselines.shipped import shipped_path
from solonav.eval.metrics import aggregate
from solonav.eval.published import CROWDNAV, PAPER_TABLE_II, PAPER_TABLE_III
from solonav.eval.results import GroupFile, file_digest, result_row, row_metrics, stored_header
from solonav.eval.runner import EpisodeResult, EpisodeSpec, iter_episodes, ray_episodes, run_episode
from solonav.eval.tables import Column, fmt, write_grouped_tables
from solonav.utils.io import atomic_write_text, nan_to_null
from solonav.utils.validation import ConfigError, check_in

SETTINGS = ("visible", "invisible")
SCENARIOS = ("circle_crossing", "square_crossing")
REPLAY_SCENARIOS = ("eth", "hotel", "univ", "zara1", "zara2")
REPLAY_CROWDS = {"invisible": "replay", "visible": "replay_social_force"}  # setting -> crowd model of a replay scene
TABLE4_METHODS = ("solo", "solo-dirl", "sarl", "lstm-rl", "cadrl", "orca", "social-force")
FORMAT_VERSION = 2  # 2: episode lines carry invasions_authors and safety_overrides
KINEMATICS = ("holonomic", "unicycle")


@dataclass(frozen=True)
class Method:
    """A benchmarked method: a display name, a ``solonav.policies`` name, its options, its weights file, and the
    robot it drives (``kinematics``: CrowdNav's holonomic robot, or the Fetch-like unicycle of
    :meth:`solonav.sim.robot.RobotConfig.fetch`); ``figure5``: drawn in Figure 5 (the paper's methods only);
    ``audit``: on the crossing scenarios its commands are audited by the SoLo safety check
    (:func:`solonav.eval.runner.run_episode`'s ``audit_safety``), for the methods that do not run it themselves."""

    key: str
    label: str
    policy: str
    options: tuple = ()
    weights: str | None = None  # a file whose digest goes into the results header
    per_setting: tuple = ()  # (setting, ((option, value), ...)) extra options
    weights_by_setting: tuple = ()  # (setting, file): weights that differ by setting (digested instead of weights)
    kinematics: str = "holonomic"
    figure5: bool = True
    audit: bool = True  # Table II counts the steps the safety check would change (False: the method has the check)

    def __post_init__(self) -> None:
        check_in(f"method {self.key}: kinematics", self.kinematics, KINEMATICS)

    def options_for(self, setting: str) -> dict:
        """This method's own options in ``setting`` (the results header's ``options``)."""
        extra = dict(dict(self.per_setting).get(setting, ()))
        return {**dict(self.options), **extra}

    def factory(self, setting: str) -> Callable:
        """The policy's constructor in ``setting``: with what the policy takes from the setting (the
        ``solonav.policies`` ``setting`` declarations: the value networks load the weights trained in it) and this
        method's options."""
        from solonav.policies import policy_factory, policy_options

        taken = policy_options(self.policy, {}, {"visible": setting == "visible"})
        return policy_factory(self.policy, **{**taken, **self.options_for(setting)})

    def weights_for(self, setting: str) -> str | None:
        """The weights file this method runs on in ``setting``."""
        return dict(self.weights_by_setting).get(setting, self.weights)


def _models_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "data" / "models"


def default_methods() -> dict[str, Method]:
    """Every method of the paper's comparison, the oracle-lookahead variants CrowdNav reported, and the SoLo
    ablations: a hand-set cost on the same layers, each reward without its safety check, and the shipped solo on a
    Fetch-like unicycle."""
    models = _models_dir()

    def shipped(kind: str) -> tuple:  # the value network's weights in each setting (trained with the robot seen)
        return tuple((setting, str(shipped_path(kind, setting == "visible"))) for setting in SETTINGS)

    tdirl, dirl = str(models / "solo_tdirl.pt"), str(models / "solo_dirl.pt")
    no_safety = (("safety", False),)
    methods = [
        Method("solo", "SoLo T-DIRL", "solo", weights=tdirl, audit=False),
        Method("solo-dirl", "SoLo DIRL", "solo-dirl", weights=dirl, audit=False),
        # the same planner on a hand-set cost of the same layers: what learning buys (its weights live in its source)
        Method("solo-handset", "SoLo, hand-set cost", "solo-handset",
               weights=str(Path(__file__).resolve().parents[1] / "planning" / "handset.py"), audit=False),
        Method("sarl", "SARL", "sarl", weights_by_setting=shipped("sarl")),
        Method("lstm-rl", "LSTM-RL", "lstm-rl", weights_by_setting=shipped("lstm_rl")),
        Method("cadrl", "CADRL", "cadrl", weights_by_setting=shipped("cadrl")),
        Method("sarl-oracle", "SARL (oracle)", "sarl", (("lookahead", "oracle"),), weights_by_setting=shipped("sarl"),
               figure5=False),
        Method("lstm-rl-oracle", "LSTM-RL (oracle)", "lstm-rl", (("lookahead", "oracle"),),
               weights_by_setting=shipped("lstm_rl"), figure5=False),
        Method("cadrl-oracle", "CADRL (oracle)", "cadrl", (("lookahead", "oracle"),),
               weights_by_setting=shipped("cadrl"), figure5=False),
        Method("orca", "ORCA", "orca", per_setting=(("visible", (("safety_space", 0.15),)),
                                                     ("invisible", (("safety_space", 0.0),)))),
        Method("social-force", "Social force", "social-force"),
        Method("solo-no-safety", "SoLo T-DIRL, no safety check", "solo", no_safety, tdirl, figure5=False),
        Method("solo-dirl-no-safety", "SoLo DIRL, no safety check", "solo-dirl", no_safety, dirl, figure5=False),
        Method("solo-fetch", "SoLo T-DIRL, Fetch-like unicycle", "solo", weights=tdirl, kinematics="unicycle",
               figure5=False, audit=False),
    ]
    return {m.key: m for m in methods}


# --- statistics -------------------------------------------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (95 % by default); (0, 1) for ``n == 0``."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


# --- the benchmark ----------------------------------------------------------------------------------------------
@dataclass
class BenchmarkConfig:
    out: str = "out/benchmark"
    episodes: int = 500
    split: str = "test"
    methods: tuple[str, ...] = tuple(default_methods())
    settings: tuple[str, ...] = SETTINGS
    scenarios: tuple[str, ...] = SCENARIOS
    workers: int | None = None
    ray_address: str | None = None
    figure_index: int = 0  # Figure 5's case
    demo_cases: int = 200  # Table III: demonstration cases per demonstrator (CrowdNav test cases)
    table3: bool = True
    rerun_changed: bool = False  # groups whose stored configuration differs (e.g. retrained weights) start again

    def __post_init__(self) -> None:
        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise ConfigError(f"episodes must be a positive integer, got {self.episodes!r}")
        check_in("split", self.split, ("val", "test"))
        known = default_methods()
        for key in self.methods:
            check_in("method", key, known)
        for setting in self.settings:
            check_in("setting", setting, SETTINGS)
        for scenario in self.scenarios:
            check_in("scenario", scenario, SCENARIOS + REPLAY_SCENARIOS)
        if not self.methods or not self.settings or not self.scenarios:
            raise ConfigError("methods, settings and scenarios must each name at least one")
        from solonav.sim.scenarios import case_range

        for scenario in self.scenarios:  # the recorded scenes have 100 test cases: refused now, not at case 100
            case_range(self.split, 0, self.episodes, scenario=scenario)


def world_config(setting: str, kinematics: str = "holonomic", scenario: str | None = None):
    """CrowdNav's world (5 ORCA humans) with the robot visible or not: CrowdNav's holonomic robot, or the
    Fetch-like unicycle (``kinematics="unicycle"``, :meth:`~solonav.sim.robot.RobotConfig.fetch`). For a recorded
    ``scenario`` (``REPLAY_SCENARIOS``), its crowd model by the setting (``REPLAY_CROWDS``) and its time limit."""
    from solonav.sim.robot import RobotConfig
    from solonav.sim.world import WorldConfig, scenario_world_config

    check_in("kinematics", kinematics, KINEMATICS)
    visible = setting == "visible"
    config = WorldConfig(robot=RobotConfig.fetch(visible) if kinematics == "unicycle" else RobotConfig(visible=visible))
    if scenario in REPLAY_SCENARIOS:
        config = scenario_world_config(scenario, config, human_policy=REPLAY_CROWDS[setting])
    return config


def group_header(method: Method, setting: str, scenario: str, split: str) -> dict:
    from solonav import __version__

    header = {"format": FORMAT_VERSION, "method": method.key, "policy": method.policy,
              "options": method.options_for(setting), "weights_sha256": file_digest(method.weights_for(setting)),
              "kinematics": method.kinematics, "setting": setting, "scenario": scenario, "split": split,
              "solonav": __version__}
    if audited(method, scenario):
        header["audit_safety"] = True
    if scenario in REPLAY_SCENARIOS:  # the cases and the crowd model of a recorded scene
        from solonav.sim.replay import CASES_VERSION

        header.update(cases_version=CASES_VERSION, crowd=REPLAY_CROWDS[setting])
    return header


def audited(method: Method, scenario: str) -> bool:
    """Whether ``method``'s episodes in ``scenario`` are audited by the safety check (Table II's crossings only)."""
    return method.audit and scenario in SCENARIOS


def _open_groups(config: BenchmarkConfig, out: Path, log: Callable[[str], None] = lambda message: None,
                 ) -> list[tuple[Method, str, str, GroupFile]]:
    """Every (method, setting, scenario) group of ``config`` with its results file (what earlier runs finished).
    A file of another configuration is refused, or with ``config.rerun_changed`` started again."""
    methods = default_methods()
    groups = []
    for scenario in config.scenarios:
        for setting in config.settings:
            for key in config.methods:
                method = methods[key]
                weights = method.weights_for(setting)
                if weights is not None and not Path(weights).is_file():
                    raise ConfigError(f"method {key}: no weights at {weights}")
                header = group_header(method, setting, scenario, config.split)
                path = out / "episodes" / f"{scenario}__{setting}__{key}.jsonl"
                stored = stored_header(path) if config.rerun_changed else None
                if stored not in (None, header):
                    changed = (sorted(k for k in {*stored, *header} if stored.get(k) != header.get(k))
                               if isinstance(stored, dict) else ["header"])
                    log(f"{path.name}: its configuration changed ({', '.join(changed)}); running the group again")
                    path.unlink()
                groups.append((method, setting, scenario, GroupFile.open(path, header)))
    return groups


def _missing_results(config: BenchmarkConfig, method: Method, setting: str, scenario: str,
                     group: GroupFile) -> Iterable[EpisodeResult]:
    """The episodes of ``group`` that no earlier run finished, run on workers or Ray as they come."""

    missing = [EpisodeSpec(scenario, config.split, i) for i in range(config.episodes) if i not in group.episodes]
    if not missing:
        return ()
    factory = method.factory(setting)
    wc = world_config(setting, method.kinematics, scenario)
    audit = audited(method, scenario)
    if config.ray_address:
        return ray_episodes(factory, missing, wc, config.ray_address, audit_safety=audit)
    return iter_episodes(factory, missing, wc, workers=config.workers, audit_safety=audit)


def run_benchmark(config: BenchmarkConfig, *, progress: bool = False,
                  log: Callable[[str], None] = print) -> dict:
    """Run every missing episode, then write Tables II and III and Figure 5; returns the summary rows."""
    out = Path(config.out)
    groups = _open_groups(config, out, log)
    finished = sum(len([i for i in g.episodes if i < config.episodes]) for *_, g in groups)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(groups) * config.episodes, initial=finished, desc="episodes", unit="ep")
    t0 = time.perf_counter()
    ran = 0
    for method, setting, scenario, group in groups:
        for result in _missing_results(config, method, setting, scenario, group):
            group.append(result_row(result))
            ran += 1
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    rows = [summarize_group(method, setting, scenario, group, config.episodes)
            for method, setting, scenario, group in groups]
    crossing = [r for r in rows if r["scenario"] in SCENARIOS]
    if crossing:
        write_table2(crossing, out)
    if len(crossing) < len(rows):
        from solonav.eval.table4 import write_table4

        write_table4([r for r in rows if r["scenario"] in REPLAY_SCENARIOS], out, config.split)
    summary = {"rows": rows, "episodes_run": ran, "episodes_reused": finished, "wall_time_s": round(wall, 1)}
    figure = write_figure5(config, out) if crossing else None
    if figure is not None:
        summary["figure5"] = str(figure)
    if config.table3 and crossing:
        summary["table3"] = write_table3(config, out, rows, log)
    atomic_write_text(out / "summary.json", json.dumps(nan_to_null(summary), indent=2) + "\n")
    return summary


def summarize_group(method: Method, setting: str, scenario: str, group: GroupFile, episodes: int) -> dict:
    """Table II's figures for one group, from its first ``episodes`` cases."""
    rows = [group.episodes[i] for i in range(episodes) if i in group.episodes]
    if len(rows) < episodes:
        raise ConfigError(f"{group.path}: {len(rows)} of {episodes} episodes finished")
    metrics = [row_metrics(r) for r in rows]
    agg = aggregate(metrics)
    n = len(metrics)
    for key in ("success", "collision", "timeout"):
        count = sum(m.outcome == key for m in metrics)
        agg[f"{key}_ci"] = wilson_interval(count, n)
    agg["plan_ms"] = 1000 * float(np.mean([r["plan_time"] for r in rows]))
    return {"method": method.key, "label": method.label, "setting": setting, "scenario": scenario, **agg}


TABLE2 = (Column("success_rate", "success [95% CI]", published_digits=2),
          Column("collision_rate", "collision [95% CI]", published_digits=2), Column("timeout_rate", "timeout"),
          Column("nav_time", "time (s)", 2), Column("path_length", "path (m)", 2),
          Column("discomfort_freq", "discomfort"), Column("invasion_rate", "invasion/m", 4),
          Column("invasion_rate_authors", "invasion/m (authors)", 4), Column("svcr", "SVCR", 4),
          Column("safety_override_rate", "safety overrides"), Column("safety_audit_rate", "check would change"),
          Column("plan_ms", "plan ms/step", 2))
TABLE2_COLUMNS = tuple(c.key for c in TABLE2)
_TABLE2_PREAMBLE = (
    "# Table II: navigation benchmark\n\n"
    "Rates over all episodes with 95 % Wilson intervals; time and path over successful episodes; "
    "discomfort = steps closer than 0.2 m / all steps; invasion = social-circle entries per metre, the "
    "circles from the density of the other people (ours) or with the robot counted in it (authors', the "
    "definition of the paper's rows); SVCR = people's sudden velocity changes in the robot's local grid "
    "per metre; safety overrides = steps whose command the safety check changed / all steps (- for a "
    "policy without one); check would change = steps whose command the same check would have changed, the command "
    "executed as given / all steps (the methods without the check).\n")


def _published_rows(scenario: str, setting: str) -> list[tuple[str, str, dict]]:
    out = []
    for source, table in (("paper", PAPER_TABLE_II), ("CrowdNav", CROWDNAV)):
        for label, figures in table.get((scenario, setting), {}).items():
            out.append((label, source, figures))
    return out


def write_table2(rows: list[dict], out: Path) -> tuple[Path, Path]:
    """Table II as Markdown (one table per scenario and setting, published rows beside ours) and CSV."""
    ordered = sorted(rows, key=lambda r: (SCENARIOS.index(r["scenario"]), SETTINGS.index(r["setting"])))
    return write_grouped_tables(
        ordered, out, "table2", _TABLE2_PREAMBLE, TABLE2,
        lambda scenario, setting, r: f"{scenario}, robot {setting} ({r['episodes']} {r.get('split', '')}cases)",
        published=_published_rows)


def write_figure5(config: BenchmarkConfig, out: Path) -> Path | None:
    """Figure 5: each method's trajectory on the same case (circle crossing, visible, ``figure_index``)."""
    from solonav.eval.plots import plot_methods
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World

    scenario = "circle_crossing" if "circle_crossing" in config.scenarios else config.scenarios[0]
    setting = "visible" if "visible" in config.settings else config.settings[0]
    methods = default_methods()
    spec = EpisodeSpec(scenario, config.split, config.figure_index)
    trajectories, outcomes = {}, {}
    for key in config.methods:
        method = methods[key]
        if not method.figure5:
            continue
        policy = method.factory(setting)()
        result = run_episode(World(world_config(setting, method.kinematics)), policy, spec, keep_trajectory=True)
        trajectories[method.label] = result.trajectory
        outcomes[method.label] = result.metrics.outcome
    if not trajectories:
        return None
    scene = make_scene(scenario, config.split, config.figure_index)
    return plot_methods(trajectories, scene, out / "figure5.png", outcomes=outcomes,
                        title=f"{scenario} {config.split} case {config.figure_index}, robot {setting}")


def write_table3(config: BenchmarkConfig, out: Path, rows: list[dict], log: Callable[[str], None]) -> dict:
    """Table III: ranking accuracy of SoLo T-DIRL and SoLo DIRL on held-out demonstrations, and SVCR.

    The demonstrations are recorded afresh on CrowdNav *test* cases (seeds 1000+, never used in training), every
    scripted demonstrator on the first ``demo_cases`` of them, robot visible; accuracy is over all their distinct
    sample pairs, with 95 % intervals (and the T-DIRL - DIRL margin's) from a paired bootstrap over the cases
    (:func:`solonav.irl.ranking.compare_reward_models`). The planners' SVCR is their closed-loop SVCR on circle
    crossing, robot visible (Table II). Returns {"methods": rows, "margin": difference}.
    """
    from solonav.demos.collect import collect
    from solonav.demos.presets import builtin_names
    from solonav.irl.ranking import SPLITS, compare_ranked, dataset_svcr, load_for_ranking, ranking_metrics
    from solonav.sim.recording import DemoDataset

    demos = out / "demos"
    demonstrators = builtin_names()  # the built-in presets, in their listed order (the recording order)
    if len(DemoDataset.open(demos, create=True).entries) < len(demonstrators) * config.demo_cases:
        log(f"recording {len(demonstrators)} x {config.demo_cases} demonstrations on test cases into {demos}")
        for name in demonstrators:
            collect(name, "circle_crossing", config.demo_cases, demos, split="test", progress=False,
                    workers=config.workers or os.cpu_count() or 1)
    models = _models_dir()
    closed_loop = {(r["method"]): r for r in rows if r["scenario"] == "circle_crossing" and r["setting"] == "visible"}
    table = {}
    shipped = {"SoLo T-DIRL": ("solo", models / "solo_tdirl.pt"), "SoLo DIRL": ("solo-dirl", models / "solo_dirl.pt")}
    loaded = {label: load_for_ranking(path, demos, SPLITS) for label, (_, path) in shipped.items()}
    boot = compare_ranked(loaded)
    for label, (key, _) in shipped.items():
        ranking = ranking_metrics(loaded[label])
        table[label] = {"accuracy": ranking["ranking_accuracy"], "accuracy_ci": boot["models"][label]["ci"],
                        "pairs": ranking.get("pairs"),
                        "svcr": closed_loop[key]["svcr"] if key in closed_loop else None}
    margin = boot["differences"]["SoLo T-DIRL - SoLo DIRL"]
    leveled = compare_ranked(loaded, best_levels=True)
    for label in shipped:
        table[label].update(accuracy_best_level=leveled["models"][label]["accuracy"],
                            reward_level=leveled["reward_levels"][label])
    margin_leveled = leveled["differences"]["SoLo T-DIRL - SoLo DIRL"]
    human = dataset_svcr(demos)
    table["Human"] = {"accuracy": None, "pairs": None, "svcr": human["svcr"], "episodes": human["episodes"]}
    md = io.StringIO()
    md.write("# Table III: trajectory ranking\n\n")
    md.write(f"Accuracy: held-out pairs of {human['episodes']} demonstrations recorded on CrowdNav test cases "
             f"0-{config.demo_cases - 1} by {len(demonstrators)} scripted demonstrators (a pair is correct when "
             "the one with the higher SVCR gets the lower discounted reward). SVCR: the planners in closed loop "
             "(circle crossing, robot visible, Table II); Human: the demonstrations, measured the same way. "
             f"Intervals: 95 % from a paired bootstrap over the {boot['clusters']} test cases, each with all its "
             f"demonstrations ({boot['resamples']} resamples).\n\n")
    md.write("| method | accuracy (ours) | 95 % interval | SVCR (ours) | accuracy (paper) | SVCR (paper) |\n"
             "|---|---|---|---|---|---|\n")
    for label, figures in table.items():
        paper = PAPER_TABLE_III.get(label, {})
        ci = figures.get("accuracy_ci")
        md.write(f"| {label} | {_pct(figures['accuracy'])} | {_pct_interval(ci)} | {fmt(figures['svcr'], 4)} | "
                 f"{_pct(paper.get('accuracy'))} | {fmt(paper.get('svcr'), 4)} |\n")
    md.write(f"\nT-DIRL - DIRL: {100 * margin['value']:+.1f} points, 95 % interval "
             f"{_pct_interval(margin['ci'], '+')} (paper: +21.8).\n")
    if "note" in boot:
        md.write(f"\nNote: {boot['note']}.\n")
    md.write("\nWith each reward at the constant level that ranks these pairs best (`solonav eval-irl --best-level`; "
             "MEDIRL never sees the level and the planner ignores it): "
             + ", ".join(f"{label} {_pct(table[label]['accuracy_best_level'])} (level "
                         f"{table[label]['reward_level']:+.2f})" for label in shipped)
             + f"; T-DIRL - DIRL {100 * margin_leveled['value']:+.1f} points, 95 % interval "
             f"{_pct_interval(margin_leveled['ci'], '+')}.\n")
    atomic_write_text(out / "table3.md", md.getvalue())
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["method", "accuracy", "accuracy_low", "accuracy_high", "pairs", "svcr", "paper_accuracy",
                     "paper_svcr", "accuracy_best_level", "reward_level"])
    for label, figures in table.items():
        paper = PAPER_TABLE_III.get(label, {})
        low, high = figures.get("accuracy_ci") or (None, None)
        writer.writerow([label, figures["accuracy"], low, high, figures["pairs"], figures["svcr"],
                         paper.get("accuracy"), paper.get("svcr"), figures.get("accuracy_best_level"),
                         figures.get("reward_level")])
    atomic_write_text(out / "table3.csv", buffer.getvalue())
    return {"methods": table, "margin": margin, "margin_best_level": margin_leveled}


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:.1f}%"


def _pct_interval(interval, sign: str = "") -> str:
    from solonav.irl.ranking import format_interval

    return "-" if interval is None else format_interval(interval, sign)


def parse_list(name: str, text: str | Sequence[str], allowed: Iterable[str]) -> tuple[str, ...]:
    """A comma-separated list of names, each checked against ``allowed``."""
    items = [t for t in (text.split(",") if isinstance(text, str) else text) if t]
    allowed = list(allowed)
    for item in items:
        check_in(name, item, allowed)
    return tuple(items)
