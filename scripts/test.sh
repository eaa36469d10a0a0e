#!/usr/bin/env bash
# Run the test suite (sets up .venv first if needed). Extra arguments go to pytest, e.g.
# test/test_graph.py -q for one file (without a path: every file under test/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh
# Foxglove's MCAP and ROS 2 message readers (Node.js) for test_bag_foxglove.py
if [ ! -d .venv/npm/node_modules ] || [ test/js/package.json -nt .venv/npm/package.json ]; then
  mkdir -p .venv/npm && cp test/js/package.json .venv/npm/package.json
  (cd .venv/npm && npm install --silent --no-audit --no-fund)
fi
export ROS_HOME="$(mktemp -d)/ros"; export ROS_LOG_DIR="$ROS_HOME/log"; mkdir -p "$ROS_LOG_DIR"
# three workers, a file each (a file's fixtures are computed once); -n 0 for one process.
# Three on a 2-core machine: the ROS tests wait on their nodes' wall-clock runs, and with two
# workers 1.67-1.71 of the cores were busy, with three 1.79-1.84 (fresh clones through
# benchmarks/bench_tests.py, 2 runs on two workers, 6 on three: 0.58-0.60 against 0.54-0.56 s
# of wall per CPU-second, about 6 % less time for the same work).
exec .venv/bin/python -m pytest -n "${ARM_SELFORG_TEST_WORKERS:-3}" --dist loadfile "$@"
