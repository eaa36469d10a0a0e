#!/usr/bin/env bash
# The main job: the paper's ED preset, headless, 8 seeds x 1e6 steps; prints P_close, P_new.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
arm_selforg simulate --config config/ed.yaml --steps 1000000 --runs 8 "$@"
