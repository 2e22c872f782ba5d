"""``solonav ros launch``: roslaunch with solonav's ROS package (``solonav/ros/package``) on ROS_PACKAGE_PATH.

The package holds the launch files, the RViz config and one node executable (``nodes/solonav_ros``) that runs
``solonav ros ...`` in the Python that launched it (``SOLONAV_PYTHON``), so every node uses this installation.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from solonav.utils.validation import ConfigError

PACKAGE = Path(__file__).resolve().parent / "package"


def launch_environment() -> dict[str, str]:
    """The environment roslaunch needs to find solonav's package and run its nodes in this Python."""
    env = dict(os.environ)
    paths = [str(PACKAGE)] + [p for p in env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    env["ROS_PACKAGE_PATH"] = os.pathsep.join(paths)
    env["SOLONAV_PYTHON"] = sys.executable
    return env


def launch_file(name: str) -> Path:
    """A launch file of the package by name, or a path."""
    path = Path(name)
    if not path.is_file():
        path = PACKAGE / "launch" / name
    if not path.is_file():
        choices = sorted(p.name for p in (PACKAGE / "launch").glob("*.launch"))
        raise ConfigError(f"launch file {name!r} is neither a file nor one of solonav's {choices}")
    return path


def launch(name: str, arguments: list[str]) -> int:
    """Replace this process with ``roslaunch FILE ARGUMENTS`` (Debian's, from python3-roslaunch)."""
    roslaunch = shutil.which("roslaunch")
    if roslaunch is None:
        raise ConfigError("roslaunch is not installed: apt-get install -y --no-install-recommends python3-roslaunch "
                          "(or bash scripts/install_ros.sh)")
    os.execve(roslaunch, [roslaunch, str(launch_file(name)), *arguments], launch_environment())
