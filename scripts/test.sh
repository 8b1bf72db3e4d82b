#!/usr/bin/env bash
# Set up (once) and run the whole test suite. Extra arguments go to pytest (e.g. -m "not slow").
exec "$(dirname "${BASH_SOURCE[0]}")/with_env.sh" python -m pytest tests "$@"
