#!/usr/bin/env bash
# Set up (once) and run the test suite. Arguments go to pytest as they are: with none it runs every
# test (pytest.ini's testpaths), `tests/test_x.py` or `tests/test_x.py::test_y` select, `-m "not slow"`
# skips the slow end-to-end tests. Every run ends with its 15 slowest tests (pytest.ini).
exec "$(dirname "${BASH_SOURCE[0]}")/with_env.sh" python -m pytest "$@"
