#!/usr/bin/env bash
# Set up (once, with the dev extras) and run the default test suite. Extra arguments go to pytest
# (e.g. `-m slow` for the long checks).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup_env.sh dev
python -m pytest "$@"
