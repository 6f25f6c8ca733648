#!/usr/bin/env bash
# Peer benchmark of seagrasp-map against OctoMap 1.9.7 (Debian's liboctomap-dev), in one run:
# the issue's 100,489-point seabed-and-pipe scan inserted at 1, 2 and 5 cm into both, printing
# insertion times (best of N), points per second, bytes per node, the ratios, and the share of
# voxels whose free / occupied / unknown state agrees between the two trees.
#
# usage: bench/octomap/run.sh [--repeats N] [--json]     (extra flags go to `seagrasp bench map`)
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! pkg-config --exists octomap 2>/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends liboctomap-dev octomap-tools g++ pkg-config >/dev/null
  else
    echo "bench/octomap/run.sh: liboctomap-dev is missing (apt-get install liboctomap-dev as root)" >&2
    exit 1
  fi
fi
out=target/bench-octomap
mkdir -p "$out"
# -O2, as Debian builds liboctomap itself
g++ -O2 -std=c++17 -o "$out/octomap_insert" bench/octomap/octomap_insert.cpp $(pkg-config --cflags --libs octomap)
cargo build --release -q -p seagrasp
echo "OctoMap $(pkg-config --modversion octomap) vs seagrasp-map on $(nproc) cores" >&2
target/release/seagrasp bench map --peer "$out/octomap_insert" --workdir "$out" "$@"
