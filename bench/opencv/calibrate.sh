#!/usr/bin/env bash
# Side-by-side camera calibration benchmark: seagrasp vs OpenCV (Debian's python3-opencv) on the
# same rendered chessboard images. Not a CI test. Usage: bench/opencv/calibrate.sh [WORKDIR]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
WORK=${1:-$(mktemp -d /tmp/seagrasp-opencv-bench.XXXXXX)}
# Debian's python3-opencv installs into the system Python (/usr/bin/python3), which a pyenv or
# venv python3 on PATH does not see.
PY=${PYTHON:-/usr/bin/python3}
[ -x "$PY" ] || PY=python3
if ! "$PY" -c 'import cv2' 2>/dev/null; then
  echo "installing python3-opencv (apt-get)…" >&2
  if [ "$(id -u)" -eq 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-opencv
  else
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-opencv
  fi
fi
(cd "$ROOT" && cargo build --release -q -p seagrasp)
SG="$ROOT/target/release/seagrasp"
if [ ! -f "$WORK/data/camera/board.json" ]; then
  "$SG" sim calibration-data --out "$WORK/data" --views 20 --marker-poses 6 --json > /dev/null
fi
"$SG" calibrate camera --images "$WORK/data/camera" --board 9x6 --square 0.025 \
  --out "$WORK/seagrasp" --json > "$WORK/seagrasp.json"
"$PY" "$ROOT/bench/opencv/calibrate.py" "$WORK/data/camera" "$WORK/seagrasp.json" \
  "$WORK/seagrasp/report.json"
