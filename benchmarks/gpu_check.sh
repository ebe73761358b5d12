#!/usr/bin/env bash
# The GPU check (benchmarks/gpu_check.py) under a hard time limit: CPU-GPU agreement, paper-scale
# images/s and two paper-scale missions on CUDA. About 3-5 minutes on an H100; killed after
# GPU_CHECK_TIMEOUT_S (default 480 s), exit status 124 then.
#
#   bash benchmarks/gpu_check.sh                          # on a machine with an NVIDIA GPU
#   bash benchmarks/gpu_check.sh --device cpu --small     # dry run of the script on a CPU (~1 minute)
#
# Uses .venv if there is one (else the python on PATH, with this checkout's src/ on PYTHONPATH so that
# an environment without the project installed, but with its dependencies, runs it too).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -f .venv/bin/activate ]; then
    # shellcheck disable=SC1091
    . .venv/bin/activate
fi
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}"
export PYTHONUNBUFFERED=1 MLFLOW_DISABLE_TELEMETRY=true DO_NOT_TRACK=true DVC_NO_ANALYTICS=1
export IPPAL_PROGRESS="${IPPAL_PROGRESS:-0}" CUBLAS_WORKSPACE_CONFIG="${CUBLAS_WORKSPACE_CONFIG:-:4096:8}"
exec timeout --kill-after=15 "${GPU_CHECK_TIMEOUT_S:-480}" python benchmarks/gpu_check.py "$@"
