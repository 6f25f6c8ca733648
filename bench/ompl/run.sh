#!/usr/bin/env bash
# Peer benchmark of seagrasp-plan against OMPL 1.5 RRTConnect + FCL 0.7 (Debian's libompl-dev,
# libfcl-dev), in one run: a 4-DoF SeaArm-2 problem and the §5.2 8-DoF gantry + arm problems (WP1→2, 2→3, 3→1 on the tank map
# surveyed by the simulated sensor, same map file, same capsules, same edge resolution and range),
# N seeds each, printing success, median plan times (planner + 200 shortcut attempts on both
# sides), the ratio, and the agreement of the two collision checkers on 5000 random states.
#
# usage: bench/ompl/run.sh [--seeds N] [--json]     (extra flags go to `seagrasp bench plan`)
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! pkg-config --exists ompl fcl octomap 2>/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends libompl-dev libfcl-dev liboctomap-dev libeigen3-dev g++ pkg-config >/dev/null
  else
    echo "bench/ompl/run.sh: libompl-dev / libfcl-dev missing (apt-get install them as root)" >&2
    exit 1
  fi
fi
out=target/bench-ompl
mkdir -p "$out"
g++ -O2 -o "$out/ompl_peer" bench/ompl/ompl_peer.cpp \
  $(pkg-config --cflags ompl fcl octomap) -std=c++17 -lompl -lfcl -lccd -loctomap -loctomath -lpthread
cargo build --release -q -p seagrasp
echo "OMPL $(pkg-config --modversion ompl) + FCL $(pkg-config --modversion fcl) vs seagrasp-plan on $(nproc) cores" >&2
target/release/seagrasp bench plan --peer "$out/ompl_peer" --workdir "$out" "$@"
