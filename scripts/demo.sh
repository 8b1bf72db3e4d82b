#!/usr/bin/env bash
# The main job: set up (once) and run the gait controller demo.
exec "$(dirname "${BASH_SOURCE[0]}")/with_env.sh" python -m clhero_sim_control.gait_controller_demo "$@"
