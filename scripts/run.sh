#!/usr/bin/env bash
# The main job: the paper's ED preset, headless, 8 seeds x 1e6 steps; prints P_close, P_new;
# then the node suite for a minute (arm_selforg up), printing its metrics.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
arm_selforg simulate --config config/ed.yaml --steps 1000000 --runs 8 "$@"
# ... and the ROS 2 node suite: targets, controller, metrics as processes for 60 s of real time
arm_selforg up --config config/ed.yaml --duration 60
