"""Keyboard teleoperation: a person drives the robot with the arrow keys and the episode is recorded.

The core is :class:`KeyboardPolicy`, a robot policy whose command is set by :meth:`~KeyboardPolicy.press` and
:meth:`~KeyboardPolicy.release` of keys:

- holonomic robot: each arrow press adds ``speed_step`` m/s of velocity in its direction (``mode="increment"``,
  robust to key auto-repeat), or the held arrows set the direction at full speed (``mode="hold"``: up+right
  drives diagonally, releasing stops that direction);
- unicycle robot: up/down change the forward speed by ``speed_step``, left/right the turn rate by ``turn_step``
  (``increment``), or held keys drive at full speed / turn at ``max_turn`` (``hold``);
- space stops (zero velocity); ``q`` or escape quits (the episode is abandoned, nothing is recorded).

A :class:`TeleopSession` steps a :class:`~solonav.sim.world.World` with the policy's commands, one step per
:meth:`~TeleopSession.step`; when the episode has ended (success, collision or timeout) :meth:`~TeleopSession.record`
returns it as an :class:`~solonav.sim.recording.EpisodeRecord` by replaying the commands through
:func:`~solonav.sim.recording.record_episode` (the world is deterministic, so the replay is the episode; it is
checked to be), so teleoperated episodes are recorded by exactly the same code as scripted ones.

:class:`TeleopWindow` is the thin matplotlib driver: a figure drawn with :class:`~solonav.sim.render.FrameDrawer`
whose key events go to the policy and whose timer steps the session in (scaled) real time. It works headless too
(an Agg canvas; call :meth:`~TeleopWindow.tick` and send key events through the canvas), which is how it is
tested. :func:`run_key_script` drives a session from a scripted key list (``solonav demos teleop --headless-keys``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from solonav.sim.recording import EpisodeRecord, record_episode
from solonav.sim.robot import ActionVW, ActionXY, Command
from solonav.sim.scenarios import Scene
from solonav.sim.world import EpisodeInfo, Event, Observation, World, WorldConfig
from solonav.utils.validation import ConfigError, check_in, check_positive

MODES = ("increment", "hold")
ARROWS = {"up": (0.0, 1.0), "down": (0.0, -1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}
STOP_KEYS = (" ", "space")
QUIT_KEYS = ("q", "escape")
HELP = "arrows: drive   space: stop   q / esc: quit"


def normalize_key(key: str | None) -> str | None:
    """A key name as the policy knows it (matplotlib's names; ``space`` for the space bar), or None."""
    if key is None:
        return None
    key = str(key).strip().lower() if str(key) != " " else " "
    if key in STOP_KEYS:
        return "space"
    if key in ("esc",):
        return "escape"
    return key


@dataclass(frozen=True)
class KeyboardConfig:
    """How keys become commands (see the module docstring); speeds in m/s, turn rates in rad/s."""

    mode: str = "increment"
    speed_step: float = 0.25
    turn_step: float = 0.5
    max_turn: float = 1.5

    def __post_init__(self) -> None:
        check_in("keyboard.mode", self.mode, MODES)
        check_positive("keyboard.speed_step", self.speed_step)
        check_positive("keyboard.turn_step", self.turn_step)
        check_positive("keyboard.max_turn", self.max_turn)


class KeyboardPolicy:
    """A robot policy driven by key presses and releases; every key event is logged with its step index."""

    name = "keyboard"

    def __init__(self, config: KeyboardConfig | None = None) -> None:
        self.config = config or KeyboardConfig()
        self.info: EpisodeInfo | None = None
        self._reset_keys()

    def _reset_keys(self) -> None:
        self.velocity = np.zeros(2)  # holonomic command (increment mode)
        self.v = 0.0  # unicycle command (increment mode)
        self.w = 0.0
        self.held: list[str] = []
        self.quit_requested = False
        self.step_index = 0
        self.key_log: list[list] = []  # [step, "press"/"release", key]

    def reset(self, info: EpisodeInfo) -> None:
        self.info = info
        self._reset_keys()

    # --- the robot's limits ---------------------------------------------------------------------------
    @property
    def kinematics(self) -> str:
        return self.info.robot.kinematics if self.info is not None else "holonomic"

    @property
    def v_pref(self) -> float:
        return self.info.robot.v_pref if self.info is not None else 1.0

    @property
    def max_turn(self) -> float:
        """The largest turn rate the keys command: the config's, within the robot's limit."""
        limit = self.info.robot.max_angular_speed if self.info is not None else math.inf
        return min(self.config.max_turn, limit)

    @property
    def allow_reverse(self) -> bool:
        return bool(self.info.robot.allow_reverse) if self.info is not None else False

    # --- keys -----------------------------------------------------------------------------------------
    def press(self, key: str | None) -> bool:
        """Apply a key press; returns whether the key means anything here."""
        key = normalize_key(key)
        if key in QUIT_KEYS:
            self.quit_requested = True
        elif key == "space":
            self.velocity = np.zeros(2)
            self.v = self.w = 0.0
            self.held = []
        elif key in ARROWS:
            if self.config.mode == "hold":
                if key not in self.held:
                    self.held.append(key)
            elif self.kinematics == "holonomic":
                velocity = self.velocity + self.config.speed_step * np.asarray(ARROWS[key])
                speed = float(np.hypot(*velocity))
                if speed > self.v_pref:
                    velocity *= self.v_pref / speed
                self.velocity = velocity
            else:
                dv = {"up": 1.0, "down": -1.0}.get(key, 0.0) * self.config.speed_step
                dw = {"left": 1.0, "right": -1.0}.get(key, 0.0) * self.config.turn_step
                v_min = -self.v_pref if self.allow_reverse else 0.0
                self.v = float(min(max(self.v + dv, v_min), self.v_pref))
                self.w = float(min(max(self.w + dw, -self.max_turn), self.max_turn))
        else:
            return False
        self.key_log.append([self.step_index, "press", key])
        return True

    def release(self, key: str | None) -> bool:
        """Apply a key release (it matters in ``hold`` mode only); returns whether the key was held."""
        key = normalize_key(key)
        if key in self.held:
            self.held.remove(key)
            self.key_log.append([self.step_index, "release", key])
            return True
        return False

    def command(self) -> Command:
        """The command the keys imply now."""
        if self.kinematics == "holonomic":
            if self.config.mode == "hold":
                direction = np.sum([ARROWS[k] for k in self.held], axis=0) if self.held else np.zeros(2)
                norm = float(np.hypot(*direction))
                velocity = direction / norm * self.v_pref if norm > 0 else np.zeros(2)
            else:
                velocity = self.velocity
            return ActionXY(float(velocity[0]), float(velocity[1]))
        if self.config.mode == "hold":
            forward = 1.0 if "up" in self.held else (-1.0 if "down" in self.held and self.allow_reverse else 0.0)
            turn = float("left" in self.held) - float("right" in self.held)
            return ActionVW(self.v_pref * forward, self.max_turn * turn)
        return ActionVW(self.v, self.w)

    def act(self, observation: Observation) -> Command:
        command = self.command()
        self.step_index += 1
        return command

    def describe(self) -> dict:
        return {"name": "keyboard", "kind": "keyboard", **dataclasses.asdict(self.config), "keys": self.key_log}


class CommandReplay:
    """A policy replaying a list of commands, one per step (used to record a teleoperated episode)."""

    name = "replay"

    def __init__(self, commands: list[Command]) -> None:
        self.commands = list(commands)
        self.k = 0

    def reset(self, info: EpisodeInfo) -> None:
        self.k = 0

    def act(self, observation: Observation) -> Command:
        if self.k >= len(self.commands):
            raise RuntimeError("the replayed episode runs longer than the recorded one (the world is not "
                               "deterministic)")
        command = self.commands[self.k]
        self.k += 1
        return command


@dataclass
class TeleopSession:
    """One teleoperated episode: a world reset to ``scene``, stepped with the keyboard policy's commands.

    ``scenario``/``split``/``index`` identify the case in the record; ``meta`` is added to the record's meta.
    """

    scene: Scene
    config: WorldConfig = field(default_factory=WorldConfig)
    policy: KeyboardPolicy = field(default_factory=KeyboardPolicy)
    scenario: str = "custom"
    split: str = "train"
    index: int = 0
    episode_id: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.world = World(self.config)
        self.observation = self.world.reset(self.scene)
        self.policy.reset(self.world.episode_info())
        self.commands: list[Command] = []
        self.last_event = Event.NOTHING
        self._named = bool(self.episode_id)
        if not self.episode_id:  # completed by record(): two takes of one case must not share an id
            self.episode_id = f"keyboard-{self.scenario}-{self.split}-{int(self.index):05d}"

    @property
    def done(self) -> bool:
        return self.world.done

    @property
    def aborted(self) -> bool:
        return self.policy.quit_requested and not self.world.done

    @property
    def finished(self) -> bool:
        """Nothing more to step: the episode ended or the operator quit."""
        return self.world.done or self.policy.quit_requested

    def step(self) -> Event:
        """One world step under the keys' current command (nothing once finished)."""
        if self.finished:
            return self.last_event
        command = self.policy.act(self.observation)
        result = self.world.step(command)
        self.commands.append(command)
        self.observation = result.observation
        self.last_event = result.event
        return result.event

    @property
    def outcome(self) -> str:
        if self.world.done:
            return self.last_event.value
        return "aborted" if self.policy.quit_requested else "running"

    def record(self) -> EpisodeRecord:
        """The finished episode as an EpisodeRecord (an abandoned or unfinished one cannot be recorded).

        Without an ``episode_id`` given, its id is ``keyboard-<scenario>-<split>-<index:05d>-<take>``, ``take``
        8 hex digits of a digest of the commands driven: another operator's take of the same case (or another
        take of one's own) gets another id, so neither replaces the other in a dataset.
        """
        if not self.world.done:
            raise ConfigError(f"episode {self.episode_id} is {self.outcome}, not finished; only an episode that "
                              "ended (success, collision or timeout) is recorded")
        replay = World(self.config)
        record = record_episode(replay, CommandReplay(self.commands), self.scene, episode_id=self.episode_id,
                                demonstrator=self.policy.describe(), scenario=self.scenario, split=self.split,
                                index=self.index)
        record.meta.update(self.meta)
        if not self._named:
            take = hashlib.sha256(np.ascontiguousarray(record.commands, dtype=float).tobytes()).hexdigest()[:8]
            self.episode_id = f"keyboard-{self.scenario}-{self.split}-{int(self.index):05d}-{take}"
            self._named = True
            record.meta["episode_id"] = self.episode_id
        live = self.world.trajectory()
        if not (np.array_equal(live.robot_pos, record.robot_pos) and np.array_equal(live.human_pos, record.human_pos)):
            raise RuntimeError("replaying the teleoperated commands did not reproduce the episode")
        return record


def parse_key_script(text: str) -> list[str]:
    """``"up*4,.,left,!left,space"`` into one token per step: a key press ``KEY``, a release ``!KEY``, nothing
    ``.`` (or ``wait``, or an empty item), each optionally repeated ``*N`` steps."""
    tokens: list[str] = []
    for raw in str(text).split(","):
        item = raw.strip()
        count = 1
        if "*" in item:
            item, _, n = item.rpartition("*")
            item = item.strip()
            if not n.strip().isdigit() or int(n) < 1:
                raise ConfigError(f"--headless-keys: bad repeat count in {raw.strip()!r} (use KEY*N, N >= 1)")
            count = int(n)
        name = item[1:] if item.startswith("!") else item
        name = "." if name in ("", ".", "wait") else normalize_key(name)
        if name != "." and name not in ARROWS and name != "space" and name not in QUIT_KEYS:
            raise ConfigError(f"--headless-keys: unknown key {item!r}; use up, down, left, right, space, q, "
                              "'.' (no key) and '!KEY' (release)")
        token = "." if name == "." else ("!" + name if item.startswith("!") else name)
        tokens += [token] * count
    return tokens


def run_key_script(session: TeleopSession, keys: list[str] | str, *, max_steps: int | None = None) -> str:
    """Drive ``session`` with one scripted key token per step (then no keys) until it ends; returns the outcome."""
    tokens = parse_key_script(keys) if isinstance(keys, str) else list(keys)
    k = 0
    while not session.finished and (max_steps is None or k < max_steps):
        if k < len(tokens):
            token = tokens[k]
            if token.startswith("!"):
                session.policy.release(token[1:])
            elif token != ".":
                session.policy.press(token)
        k += 1
        if not session.finished:
            session.step()
    return session.outcome


# --- the window ----------------------------------------------------------------------------------------------
def has_display() -> bool:
    """Whether an interactive window can open here (a display on Linux and other X/Wayland systems)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def interactive_figure(width_px: int = 720, height_px: int = 720, dpi: float = 90):
    """A pyplot figure on an interactive backend (TkAgg, QtAgg, ...); RuntimeError if none can be used."""
    if not has_display():
        raise RuntimeError("no display available")
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend().lower()
    if backend in ("agg", "pdf", "ps", "svg", "cairo", "template") or "inline" in backend:
        for candidate in ("TkAgg", "QtAgg", "GTK4Agg", "GTK3Agg", "MacOSX", "WXAgg"):
            try:
                plt.switch_backend(candidate)
                break
            except (ImportError, RuntimeError, ValueError):
                continue
        else:
            raise RuntimeError("no interactive matplotlib backend is available (install tkinter or a Qt binding)")
    _free_keys(matplotlib.rcParams)
    fig = plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    return fig, plt


def _free_keys(rc) -> None:
    """Take the driving keys out of matplotlib's default key bindings (left/right = view back/forward, q = close)."""
    ours = set(ARROWS) | {" ", "space", "q", "escape"}
    for name in [k for k in rc if k.startswith("keymap.")]:
        rc[name] = [key for key in rc[name] if key not in ours]


class TeleopWindow:
    """A matplotlib view of a :class:`TeleopSession` whose keys drive the robot and whose timer steps it.

    ``figure``: the figure to draw in (default: a headless Agg figure); ``time_scale``: simulated seconds per
    wall-clock second of the timer (1 = real time, 0.5 = half speed).
    """

    def __init__(self, session: TeleopSession, figure=None, *, time_scale: float = 1.0, trail: int = 40) -> None:
        from solonav.sim.render import FrameDrawer, episode_limits, new_figure

        check_positive("time_scale", time_scale)
        self.session = session
        self.time_scale = float(time_scale)
        self.trail = int(trail)
        if figure is None:
            figure, ax = new_figure(640, 640)
        else:
            ax = figure.add_axes((0.1, 0.08, 0.86, 0.84))
        self.figure = figure
        self.ax = ax
        radius = session.config.robot.radius
        self.drawer = FrameDrawer(ax, session.scene, robot_radius=radius,
                                  limits=episode_limits(None, session.scene, radius, margin=1.0))
        self.title = ax.set_title(HELP, fontsize=10)
        self.timer = None
        self.closed = False
        self.on_quit = None  # called when the operator quits (the interactive driver closes the window)
        self._cids = [figure.canvas.mpl_connect("key_press_event", self.on_key_press),
                      figure.canvas.mpl_connect("key_release_event", self.on_key_release)]
        self.redraw()

    @property
    def interval_ms(self) -> int:
        return max(1, int(round(1000 * self.session.world.time_step / self.time_scale)))

    # --- events ---------------------------------------------------------------------------------------
    def on_key_press(self, event) -> None:
        self.session.policy.press(getattr(event, "key", None))
        if self.session.finished:
            self._finish()
        if self.session.policy.quit_requested and self.on_quit is not None:
            self.on_quit()

    def on_key_release(self, event) -> None:
        self.session.policy.release(getattr(event, "key", None))

    def tick(self) -> None:
        """One step of the session and a redraw (the timer's callback)."""
        if self.session.finished:
            self._finish()
            return
        self.session.step()
        self.redraw()
        if self.session.finished:
            self._finish()

    # --- drawing --------------------------------------------------------------------------------------
    def redraw(self) -> None:
        from solonav.sim.render import FrameState

        traj = self.session.world.trajectory()
        self.drawer.update(FrameState.from_trajectory(traj, len(traj.times) - 1, self.trail))
        command = self.session.policy.command()
        status = {"running": HELP}.get(self.session.outcome, f"episode over: {self.session.outcome}; "
                                                              "close the window")
        self.title.set_text(f"{status}\ncommand ({command[0]:+.2f}, {command[1]:+.2f})")
        self.figure.canvas.draw_idle()

    def _finish(self) -> None:
        if self.timer is not None:
            self.timer.stop()
            self.timer = None
        if not self.closed:
            self.closed = True
            self.redraw()

    def start(self) -> None:
        """Start the stepping timer on the figure's canvas (interactive backends)."""
        self.timer = self.figure.canvas.new_timer(interval=self.interval_ms)
        self.timer.add_callback(self.tick)
        self.timer.start()


def run_window(session: TeleopSession, *, time_scale: float = 1.0) -> str:
    """Open an interactive window, let the operator drive until the episode ends or they quit; the outcome."""
    fig, plt = interactive_figure()
    window = TeleopWindow(session, fig, time_scale=time_scale)
    window.on_quit = lambda: plt.close(fig)
    window.start()
    plt.show()
    return session.outcome


__all__ = [
    "ARROWS",
    "CommandReplay",
    "KeyboardConfig",
    "KeyboardPolicy",
    "TeleopSession",
    "TeleopWindow",
    "has_display",
    "interactive_figure",
    "normalize_key",
    "parse_key_script",
    "run_key_script",
    "run_window",
]
