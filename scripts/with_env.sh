#!/usr/bin/env bash
# Run a command in the clhero environment: set up (once), source the workspace, localhost-only
# DDS discovery and a ROS domain of this run's own (unless ROS_DOMAIN_ID is already set).
set -eo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$root/scripts/setup_env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# 1-101: above 101 the DDS ports reach Linux's ephemeral range (clhero_core/ros_domains.py)
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 101) + 1 ))}"
cd "$root"
exec "$@"
