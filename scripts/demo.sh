#!/usr/bin/env bash
# The main job: set up (once), then the CLHeRo walks in MuJoCo through the full ROS 2 chain and a
# report is printed (and written to output/walk_report/). Options: see --help.
exec "$(dirname "${BASH_SOURCE[0]}")/with_env.sh" python -m clhero_harness.walk_report "$@"
