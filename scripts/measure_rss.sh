#!/usr/bin/env bash
# Peak memory (RSS) of `skelformer detect`, `triangulate` and `solve` on the demo trial tiled to longer captures
# (issue 15: bounded memory on long captures). A benchmark, not a test: it prints a table, checks nothing.
#
# Usage: scripts/measure_rss.sh [--lengths "1 10 100"] [--stages "detect triangulate solve"]
#                               [--work DIR] [--bin PATH] [--detect-cameras "01 02 03 04"]
#   --lengths         how many times the trial's 100 frames are repeated (default "1 10"; 100 takes about 45 min
#                     of detect on an idle core, and 7 GB of tiled video under --work)
#   --stages          which commands to measure (default all three)
#   --work            scratch folder for tiled inputs and outputs (default /tmp/skelformer-rss); tiled videos and
#                     npz files already there are reused
#   --bin             the skelformer binary (default build/bin/skelformer)
#   --detect-cameras  the demo cameras detect reads (default all four)
#
# Inputs, per length L (frames = 100 L):
#   detect       data/demo/camNN.mp4 repeated L times (scripts/tile_video.cpp: decoded once, written as MJPG AVI,
#                so every length shares the same frames; L = 1 is re-encoded too), with --no-json
#   triangulate  the 2D npz of detect at L = 1 (detected here when missing) repeated L times along frames (numpy)
#   solve        the 3D npz of triangulate at L = 1 repeated L times along frames (numpy)
# Every command runs with SKELFORMER_THREADS=1 OMP_NUM_THREADS=1 under /usr/bin/time -v; its log is
# <work>/<stage>_x<L>.log. The table gives frames, peak RSS ("Maximum resident set size", MB = 2^20 bytes), wall
# time, the output npz's size on disk and of its arrays in memory (uncompressed), and for each length after the
# first the slope: (RSS - RSS at the previous length) per 1,000 extra frames, next to the arrays' MB per 1,000
# frames. solve's network works in batches of 1,024 frames, so its workspace grows up to 1,000 frames: read its
# slope between lengths 10 and 100.
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$(pwd)
LENGTHS="1 10"
STAGES="detect triangulate solve"
WORK=/tmp/skelformer-rss
BIN=$ROOT/build/bin/skelformer
CAMS="01 02 03 04"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --lengths) LENGTHS=$2; shift 2 ;;
    --stages) STAGES=$2; shift 2 ;;
    --work) WORK=$2; shift 2 ;;
    --bin) BIN=$(realpath "$2"); shift 2 ;;
    --detect-cameras) CAMS=$2; shift 2 ;;
    -h|--help) sed -n '2,24p' "$0"; exit 0 ;;
    *) echo "measure_rss.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
export SKELFORMER_THREADS=1 OMP_NUM_THREADS=1
PY=/usr/bin/python3
DEMO=$ROOT/data/demo
CALIB=$DEMO/Calib_qualisys.toml
mkdir -p "$WORK"
ROWS=$WORK/rows.tsv
: > "$ROWS"

# Runs "$@" under /usr/bin/time -v into <work>/<stage>_x<L>.log and appends a row: stage L frames kB s output.
measure() {
  local stage=$1 L=$2 frames=$3 output=$4
  shift 4
  local log=$WORK/${stage}_x$L.log
  echo "measure_rss: $stage x$L ($frames frames) ..." >&2
  /usr/bin/time -v "$@" > "$log" 2>&1 || { echo "measure_rss: $stage x$L failed, see $log" >&2; tail -5 "$log" >&2; exit 1; }
  local kb wall
  kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$log")
  wall=$(awk '/Elapsed \(wall clock\)/ {print $NF}' "$log" |
         awk -F: '{s = 0; for (i = 1; i <= NF; ++i) s = 60 * s + $i; print s}')
  echo -e "$stage\t$L\t$frames\t$kb\t$wall\t$output" >> "$ROWS"
}

tile_video() {  # tile_video CAM L -> prints the path of the tiled video
  local tool=$WORK/tile_video out=$WORK/video_x$2/cam$1.avi
  if [[ ! -x $tool ]]; then
    g++ -O2 -std=c++17 "$ROOT/scripts/tile_video.cpp" -o "$tool" $(pkg-config --cflags --libs opencv4)
  fi
  mkdir -p "$(dirname "$out")"
  if [[ ! -s $out ]]; then  # through a temporary name: an interrupted run leaves no short video to reuse
    "$tool" "$DEMO/cam$1.mp4" "$2" "$out.part.avi" >&2
    mv "$out.part.avi" "$out"
  fi
  echo "$out"
}

run_detect() {  # run_detect L [measure]
  local L=$1 videos=()
  for c in $CAMS; do videos+=("$(tile_video "$c" "$L")"); done
  local cmd=("$BIN" detect --videos "${videos[@]}" --out "$WORK/detect_x$L" --no-json)
  if [[ ${2:-} == measure ]]; then
    measure detect "$L" $((100 * L)) "$WORK/detect_x$L/keypoints2d.npz" "${cmd[@]}"
  else
    "${cmd[@]}" > "$WORK/detect_x$L.log" 2>&1
  fi
}

# tile_npz IN OUT L AXIS0_ARRAYS... : repeats the named arrays L times along their frame axis (the axis whose
# length is the file's frame count: 1 for keypoints2d / person_ids [C, F, ...], 0 for the 3D arrays [F, ...]).
tile_npz() {
  "$PY" - "$@" <<'EOF'
import sys
import numpy as np
src, dst, times = sys.argv[1], sys.argv[2], int(sys.argv[3])
z = np.load(src)
axes = {"keypoints2d": 1, "person_ids": 1, "keypoints": 0, "confidence": 0, "reprojection_error": 0,
        "views_used": 0}
out = {k: (np.concatenate([z[k]] * times, axis=axes[k]) if k in axes else z[k]) for k in z.files}
np.savez_compressed(dst, **out)
EOF
}

for L in $LENGTHS; do
  for stage in $STAGES; do
    case $stage in
      detect) run_detect "$L" measure ;;
      triangulate)
        [[ -s $WORK/detect_x1/keypoints2d.npz ]] || run_detect 1
        in=$WORK/k2d_x$L.npz
        [[ -s $in ]] || tile_npz "$WORK/detect_x1/keypoints2d.npz" "$in" "$L"
        measure triangulate "$L" $((100 * L)) "$WORK/k3d_x$L.npz" \
          "$BIN" triangulate --calib "$CALIB" --keypoints2d "$in" --layout wholebody65 --out "$WORK/k3d_x$L.npz" ;;
      solve)
        if [[ ! -s $WORK/k3d_base.npz ]]; then
          [[ -s $WORK/detect_x1/keypoints2d.npz ]] || run_detect 1
          "$BIN" triangulate --calib "$CALIB" --keypoints2d "$WORK/detect_x1/keypoints2d.npz" --layout wholebody65 \
            --out "$WORK/k3d_base.npz" > "$WORK/k3d_base.log" 2>&1
        fi
        in=$WORK/k3d_in_x$L.npz
        [[ -s $in ]] || tile_npz "$WORK/k3d_base.npz" "$in" "$L"
        measure solve "$L" $((100 * L)) "$WORK/motion_x$L.npz" \
          "$BIN" solve --keypoints "$in" --out "$WORK/motion_x$L.npz" ;;
      *) echo "measure_rss.sh: unknown stage $stage" >&2; exit 2 ;;
    esac
  done
done

"$PY" - "$ROWS" <<'EOF'
import os
import sys
import numpy as np
rows = [l.split("\t") for l in open(sys.argv[1]).read().splitlines() if l]
order = list(dict.fromkeys(r[0] for r in rows))
rows.sort(key=lambda r: (order.index(r[0]), int(r[2])))  # by command, then length
print(f"{'command':<12} {'x':>4} {'frames':>7} {'peak RSS MB':>12} {'wall s':>8} {'file MB':>8} {'arrays MB':>10} "
      f"{'RSS MB/1k fr':>13} {'arrays MB/1k fr':>16}")
last = {}  # stage -> (frames, MB) of its previous length
for stage, L, frames, kb, wall, output in rows:
    frames, mb = int(frames), int(kb) / 2**10
    file_mb = os.path.getsize(output) / 2**20
    with np.load(output) as z:  # the output's arrays as they are in memory (the npz is compressed)
        arrays_mb = sum(z[k].nbytes for k in z.files) / 2**20
    slope = ""
    if stage in last:
        f0, m0 = last[stage]
        slope = f"{1000 * (mb - m0) / (frames - f0):.2f}"
    last[stage] = (frames, mb)
    print(f"{stage:<12} {L:>4} {frames:>7} {mb:>12.1f} {float(wall):>8.1f} {file_mb:>8.2f} {arrays_mb:>10.2f} "
          f"{slope:>13} {1000 * arrays_mb / frames:>16.3f}")
EOF
