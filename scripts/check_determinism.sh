#!/usr/bin/env bash
# ctest determinism: the same input and options give byte-identical files. Each command runs twice with a fixed
# thread count (SKELFORMER_THREADS=2, so that races between threads would show) and every output file of the two
# runs is compared byte for byte (a run that reordered a reduction, raced between threads or wrote a time stamp
# would differ):
# - triangulate the Pose2Sim static trial's 2D keypoints, then solve them with the transformer and with the
#   optimisation fit (needs ../shared/data/pose2sim-demo);
# - detect on the first frame of data/demo's four videos: keypoints2d.npz and every OpenPose JSON file;
# - capture on the first 2 frames of those videos with --overlay 2: every file of the folder (keypoints2d.npz,
#   openpose/*/*.json, keypoints3d.npz, keypoints3d.trc, motion.npz, motion.bvh, motion.glb, overlay/*.png,
#   summary.json). summary.json is compared without its wall times (the members `seconds`, `ms_per_frame` and
#   `ms_per_4_camera_frame` of `stages`), the one documented part of an output that differs between runs
#   (docs/reliability.md). Both runs write into the same folder name (the summary lists the output paths).
# detect and capture need the detector models. The outputs differ between thread counts (the batch split changes
# the order of floating-point sums); they are reproducible for one count. Exit 77 (skip) when no part can run.
# Usage: scripts/check_determinism.sh SKELFORMER_BINARY SHARED_DATA_DIR [MODELS_DIR]
set -euo pipefail
bin="$1"
demo="$2/pose2sim-demo"
root="$(cd "$(dirname "$0")/.." && pwd)"
models="${3:-$root/models}"
videos="$root/data/demo"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_determinism.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
export SKELFORMER_THREADS=2
ran=0

# same_tree A B: every file of A and B (the same list) byte-identical, summary.json without its wall times; sets
# `count` to the number of files (not in a subshell: its exit 1 must end the script).
same_tree() {
  local a="$1" b="$2"
  count=0
  cmp -s <(cd "$a" && find . -type f | sort) <(cd "$b" && find . -type f | sort) ||
    { diff <(cd "$a" && find . -type f | sort) <(cd "$b" && find . -type f | sort) || true;
      echo "FAIL: the two runs wrote different files"; exit 1; }
  while IFS= read -r f; do
    if [ "$(basename "$f")" = summary.json ]; then
      local drop='"(seconds|ms_per_frame|ms_per_4_camera_frame)":'
      cmp -s <(grep -vE "$drop" "$a/$f") <(grep -vE "$drop" "$b/$f") ||
        { diff <(grep -vE "$drop" "$a/$f") <(grep -vE "$drop" "$b/$f") || true; echo "FAIL: $f differs"; exit 1; }
    else
      cmp "$a/$f" "$b/$f" || { echo "FAIL: $f differs between the runs"; exit 1; }
    fi
    count=$((count + 1))
  done < <(cd "$a" && find . -type f | sort)
}

if [ -d "$demo" ]; then
  ran=1
  calib="$demo/S00_Calibration/Calib_qualisys.toml"
  pose="$demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial/pose"
  for run in 1 2; do
    "$bin" triangulate --calib "$calib" --keypoints2d "$pose" --layout body25b --out "$tmp/k$run.npz"
    "$bin" solve --keypoints "$tmp/k$run.npz" --out "$tmp/t$run.npz"
    "$bin" solve --keypoints "$tmp/k$run.npz" --out "$tmp/o$run.npz" --solver optim --optim-iterations 10
  done
  for f in k t o; do
    cmp "$tmp/${f}1.npz" "$tmp/${f}2.npz"
    echo "identical: $f ($(stat -c %s "$tmp/${f}1.npz") bytes)"
  done
else
  echo "skip triangulate and solve: $demo is absent"
fi

if [ -f "$models/blazepose-detector.json" ] && [ -f "$videos/cam04.mp4" ]; then
  ran=1
  v=("$videos/cam01.mp4" "$videos/cam02.mp4" "$videos/cam03.mp4" "$videos/cam04.mp4")
  for run in 1 2; do
    "$bin" detect --videos "${v[@]}" --models "$models" --frames 1 --out "$tmp/detect" >/dev/null 2>"$tmp/detect$run.log" ||
      { cat "$tmp/detect$run.log"; echo "FAIL: detect"; exit 1; }
    mv "$tmp/detect" "$tmp/detect$run"
    "$bin" capture --videos "${v[@]}" --calib "$videos/Calib_qualisys.toml" --models "$models" --frames 2 --overlay 2 \
      --out "$tmp/capture" >/dev/null 2>"$tmp/capture$run.log" || { cat "$tmp/capture$run.log"; echo "FAIL: capture"; exit 1; }
    mv "$tmp/capture" "$tmp/capture$run"
  done
  same_tree "$tmp/detect1" "$tmp/detect2"
  echo "identical: detect ($count files)"
  same_tree "$tmp/capture1" "$tmp/capture2"
  echo "identical: capture ($count files, summary.json without wall times)"
else
  echo "skip detect and capture: the detector models ($models) or data/demo are absent"
fi
[ "$ran" = 1 ] || { echo "skip: nothing to compare"; exit 77; }
