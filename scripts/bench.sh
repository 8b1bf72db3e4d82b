#!/usr/bin/env bash
# Set up (once) and run a benchmark: "chain" (the gait controller chain on ideal legs), "sim"
# (the whole stack on MuJoCo), "hw" (the EPOS cycle through the CAN hub), "odom" (leg odometry
# accuracy against MuJoCo's ground truth), "vel" (cmd_vel tracking), "terrain" (the gaits on
# slopes, steps, stairs, uneven ground and obstacles), "net" (robot and operator on two hosts:
# network namespaces, root), "rec" (the recorder's CPU, bytes and completeness), "bench" (chapter 8's
# odometry trials on the simulated test bench, docs/test-bench.md), "map" (mapping the indoor
# world, SLAM against the leg odometry alone, docs/mapping.md) or "search" (the studies on Dask and
# the gait search against the chapter-5 grid and per world, docs/gait-search.md) or "repeat" (the
# search's trial walked many times on more workers than cores, each against it walked alone);
# chain and sim when none is named. Extra options go to the script.
set -euo pipefail
here="$(dirname "${BASH_SOURCE[0]}")"
which="${1:-all}"
[[ $# -gt 0 ]] && shift
case "$which" in
  chain) exec "$here/with_env.sh" python benchmarks/gait_controller_chain.py "$@" ;;
  sim) exec "$here/with_env.sh" python benchmarks/sim_stack.py "$@" ;;
  hw) exec "$here/with_env.sh" python benchmarks/hw_bus.py "$@" ;;
  odom) exec "$here/with_env.sh" python benchmarks/odom_accuracy.py "$@" ;;
  vel) exec "$here/with_env.sh" python benchmarks/vel_tracking.py "$@" ;;
  terrain) exec "$here/with_env.sh" python benchmarks/terrain.py "$@" ;;
  net) exec "$here/with_env.sh" python benchmarks/network.py "$@" ;;
  rec) exec "$here/with_env.sh" python benchmarks/recording.py "$@" ;;
  bench) exec "$here/with_env.sh" python -m clhero_harness.bench_trials "$@" ;;
  map) exec "$here/with_env.sh" python benchmarks/mapping.py "$@" ;;
  search) exec "$here/with_env.sh" python benchmarks/gait_search.py "$@" ;;
  repeat) exec "$here/with_env.sh" python benchmarks/trial_repeatability.py "$@" ;;
  all) "$here/with_env.sh" python benchmarks/gait_controller_chain.py && exec "$here/with_env.sh" python benchmarks/sim_stack.py ;;
  *) echo "usage: $0 [chain|sim|hw|odom|vel|terrain|net|rec|bench|map|search|repeat|all] [options]" >&2; exit 2 ;;
esac
