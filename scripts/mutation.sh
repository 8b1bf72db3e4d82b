#!/usr/bin/env bash
# Mutation testing of a plain-Python core module (or "core": all of them) with cosmic-ray: lists
# the mutants its tests do not kill. Usage: ./scripts/mutation.sh MODULE|core [TEST ...]
# (scripts/mutation.py; docs/tests.md "Mutation testing"). Installs cosmic-ray on first use.
set -euo pipefail
here="$(dirname "${BASH_SOURCE[0]}")"
"$here/with_env.sh" python -c "import cosmic_ray" 2>/dev/null || "$here/with_env.sh" python -m pip install -q cosmic-ray
exec "$here/with_env.sh" python scripts/mutation.py "$@"
