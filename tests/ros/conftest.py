"""ROS test fixtures: a real roscore on a free port per test module, and solonav nodes started against it.

Without Debian's ROS packages the ROS tests skip, except where SOLONAV_REQUIRE_ROS is set (CI sets it): there a
missing ROS fails them. The plain clients in ``clients/`` run in Debian's own Python (``/usr/bin/python3``) and
import nothing of solonav: they see the nodes as any ROS program would.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from dataclasses import dataclass
from pathlib import Path

import pytest

CLIENTS = Path(__file__).resolve().parent / "clients"
DEBIAN_PYTHON = "/usr/bin/python3"


def ros_missing() -> str:
    """Why ROS 1 cannot be used here ('' when it can)."""
    if shutil.which("roscore") is None:
        return "roscore is not installed (bash scripts/install_ros.sh)"
    probe = subprocess.run([DEBIAN_PYTHON, "-c", "import rospy, genpy, rosbag"], capture_output=True, text=True)
    return "" if probe.returncode == 0 else f"Debian's python3 cannot import rospy: {probe.stderr.strip()[-200:]}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Ros:
    """A running master and the environment that points ROS programs at it."""

    env: dict
    logs: Path
    procs: list

    def start(self, name: str, *args: str) -> subprocess.Popen:
        """``solonav ARGS`` as a node process (in this test's Python), its output in ``logs/NAME.log``."""
        log = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen([sys.executable, "-m", "solonav.cli.main", *args], env=self.env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        proc.log_path = self.logs / f"{name}.log"
        self.procs.append(proc)
        return proc

    def log(self, proc) -> str:
        return Path(proc.log_path).read_text(errors="replace")

    def client(self, script: str, *args: str, timeout: float = 120.0) -> dict:
        """Run a plain rospy client (``clients/SCRIPT``) in Debian's Python; its last stdout line is JSON."""
        run = subprocess.run([DEBIAN_PYTHON, str(CLIENTS / script), *args], env=self.env, capture_output=True,
                             text=True, timeout=timeout)
        assert run.returncode == 0, f"{script} failed:\n{run.stdout[-2000:]}\n{run.stderr[-3000:]}"
        return json.loads(run.stdout.strip().splitlines()[-1])

    def run_cli(self, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "solonav.cli.main", *args], env=self.env, capture_output=True,
                              text=True, timeout=timeout)

    def stop(self, proc, sig=signal.SIGINT) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, sig)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    """A roscore of this module's own on a free port (killed afterwards with every node started through it)."""
    reason = ros_missing()
    if reason:
        if os.environ.get("SOLONAV_REQUIRE_ROS"):
            pytest.fail(f"SOLONAV_REQUIRE_ROS is set but {reason}")
        pytest.skip(reason)
    logs = tmp_path_factory.mktemp("ros")
    port = _free_port()
    uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ, ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(logs / "home"),
               ROS_LOG_DIR=str(logs / "home" / "log"), PYTHONUNBUFFERED="1")
    env.pop("ROS_IP", None)
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    master = xmlrpc.client.ServerProxy(uri)
    deadline = time.monotonic() + 30
    while True:
        try:
            master.getSystemState("/test")
            break
        except OSError:
            if time.monotonic() > deadline or core.poll() is not None:
                pytest.fail(f"roscore on port {port} did not come up")
            time.sleep(0.2)
    state = Ros(env, logs, [])
    yield state
    for proc in state.procs:
        state.stop(proc)
    os.killpg(core.pid, signal.SIGINT)
    try:
        core.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(core.pid, signal.SIGKILL)


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)
