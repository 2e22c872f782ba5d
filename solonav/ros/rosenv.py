"""Find ROS 1's Python packages from any Python: a virtual environment sees Debian's rospy only through this."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

DEBIAN_DIST_PACKAGES = Path("/usr/lib/python3/dist-packages")
ROS_PACKAGES = ("python3-rospy python3-roslaunch python3-rosbag python3-rostopic python3-rostest python3-geometry-msgs "
                "python3-sensor-msgs python3-nav-msgs python3-std-msgs python3-visualization-msgs")


class ROSUnavailable(ImportError):
    """ROS 1's Python packages are not installed where solonav can find them."""


def import_rospy():
    """``rospy``, importing it from Debian's ``dist-packages`` when this Python's own path lacks it.

    The folder is appended to ``sys.path`` (never prepended), so this environment's own packages (numpy, yaml,
    torch) keep precedence and only what it lacks (rospy, genpy, the message packages) comes from Debian.
    """
    try:
        return importlib.import_module("rospy")
    except ImportError:
        pass
    if DEBIAN_DIST_PACKAGES.is_dir() and str(DEBIAN_DIST_PACKAGES) not in sys.path:
        sys.path.append(str(DEBIAN_DIST_PACKAGES))
    try:
        return importlib.import_module("rospy")
    except ImportError as exc:
        raise ROSUnavailable(
            f"rospy is not importable ({exc}); install ROS 1 from Debian: apt-get install -y "
            f"--no-install-recommends {ROS_PACKAGES} (or run bash scripts/install_ros.sh)") from None
