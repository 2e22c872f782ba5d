#!/usr/bin/env bash
# ROS 1 (the Noetic line) from Debian's own packages, for solonav's ROS nodes and tests: rospy, roslaunch,
# rosbag, rostopic, rostest, genpy and the standard messages (roscore included). Does nothing when they are there.
# Runs apt-get as root, or through sudo.
set -euo pipefail
PACKAGES=(python3-rospy python3-roslaunch python3-rosbag python3-rostopic python3-rostest python3-geometry-msgs
          python3-sensor-msgs python3-nav-msgs python3-std-msgs python3-visualization-msgs python3-genpy
          python3-tf2-msgs)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ] && command -v roscore >/dev/null; then
  echo "ROS 1 packages already installed"
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "install_ros.sh: no apt-get here; install ROS 1 Noetic (${PACKAGES[*]}) another way" >&2
  exit 1
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
command -v roscore >/dev/null
echo "ROS 1 packages installed"
