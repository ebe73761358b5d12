#!/usr/bin/env bash
# Set up (once) and run the whole experiment on the configuration in params.yaml: `dvc repro`.
# Extra arguments go to dvc repro (e.g. a stage name).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup_env.sh
dvc repro "$@"
