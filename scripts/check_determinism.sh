#!/usr/bin/env bash
# ctest determinism: the same input and options give byte-identical files. Triangulates the Pose2Sim static
# trial's 2D keypoints, then solves them with the transformer and with the optimisation fit, twice each with a
# fixed thread count, and compares the outputs byte for byte (a run that reordered a reduction, raced between
# threads or wrote a time stamp would differ). Exit 77 (skip) without ../shared/data/pose2sim-demo.
# Usage: scripts/check_determinism.sh SKELFORMER_BINARY SHARED_DATA_DIR
set -euo pipefail
bin="$1"
demo="$2/pose2sim-demo"
if [ ! -d "$demo" ]; then
  echo "skip: $demo is absent"
  exit 77
fi
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_determinism.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
calib="$demo/S00_Calibration/Calib_qualisys.toml"
pose="$demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial/pose"
export SKELFORMER_THREADS=2
for run in 1 2; do
  "$bin" triangulate --calib "$calib" --keypoints2d "$pose" --layout body25b --out "$tmp/k$run.npz"
  "$bin" solve --keypoints "$tmp/k$run.npz" --out "$tmp/t$run.npz"
  "$bin" solve --keypoints "$tmp/k$run.npz" --out "$tmp/o$run.npz" --solver optim --optim-iterations 10
done
for f in k t o; do
  cmp "$tmp/${f}1.npz" "$tmp/${f}2.npz"
  echo "identical: $f ($(stat -c %s "$tmp/${f}1.npz") bytes)"
done
