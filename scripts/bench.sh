#!/usr/bin/env bash
# Set up (once) and run the gait controller chain benchmark.
exec "$(dirname "${BASH_SOURCE[0]}")/with_env.sh" python benchmarks/gait_controller_chain.py "$@"
