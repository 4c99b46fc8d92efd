#!/usr/bin/env bash
# ctest synth_cli: the synthetic studio from the CLI. `synth` writes a complete folder (calibration, truth,
# images) and refuses to overwrite one; `render body --calib` draws its motion through its cameras; with the
# detector models, `detect --compare` measures the detector on the rendered images against the projected truth
# and `regressor fit` renders, detects, triangulates and writes a body with the learned regressor.
# Usage: scripts/check_synth.sh SKELFORMER_BINARY SHARED_DATA_DIR MODELS_DIR
set -euo pipefail
bin="$1"
shared="$2"
models="$3"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_synth.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
export SKELFORMER_THREADS=2
s="$tmp/studio"
"$bin" synth --motion squat --frames 3 --cameras 2 --resolution 320x240 --out "$s"
for f in calibration.toml motion.npz keypoints3d_wholebody65.npz keypoints2d_wholebody65.npz cam01/000000.png \
         cam02/000002.png; do
  [ -s "$s/$f" ] || { echo "FAIL: synth did not write $f"; exit 1; }
done
[ ! -e "$s.partial" ] || { echo "FAIL: synth left $s.partial"; exit 1; }
if "$bin" synth --motion squat --frames 3 --out "$s" 2>"$tmp/err"; then
  echo "FAIL: synth overwrote an existing folder"; exit 1
fi
grep -q "exists" "$tmp/err" || { echo "FAIL: no 'exists' in: $(cat "$tmp/err")"; exit 1; }
if "$bin" synth --motion moonwalk --out "$tmp/x" 2>"$tmp/err"; then echo "FAIL: unknown motion accepted"; exit 1; fi
grep -q "moonwalk" "$tmp/err" || { echo "FAIL: the error does not name the motion"; exit 1; }
[ ! -e "$tmp/x" ] && [ ! -e "$tmp/x.partial" ] || { echo "FAIL: a failed synth left output"; exit 1; }
"$bin" render body --calib "$s/calibration.toml" --poses "$s/motion.npz" --frames 0,2 --out "$tmp/r"
for f in cam01_000000.png cam02_000001.png; do
  [ -s "$tmp/r/$f" ] || { echo "FAIL: render --calib did not write $f"; exit 1; }
done
echo "ok: synth and render --calib"
if [ ! -f "$models/blazepose-detector.json" ]; then
  echo "skip: the detector models are absent ($models; scripts/setup.sh fetches them)"
  exit 77
fi
w="$tmp/walk"
"$bin" synth --motion walk --frames 2 --cameras 4 --resolution 640x480 --distance 3 --out "$w"
"$bin" detect --videos "$w/cam01" "$w/cam02" "$w/cam03" "$w/cam04" --out "$tmp/d" --no-json \
  --compare "$w/keypoints2d_wholebody65.npz" --compare-layout wholebody65 >"$tmp/agree.txt"
grep -q "^left_shoulder " "$tmp/agree.txt" || { echo "FAIL: no agreement table"; cat "$tmp/agree.txt"; exit 1; }
clip="$(ls "$shared"/aist-smpl/*.npz 2>/dev/null | head -1 || true)"
if [ -z "$clip" ]; then
  echo "skip: no AIST++ clip under $shared/aist-smpl for the regressor fit"
  exit 77
fi
mkdir "$tmp/poses" && cp "$clip" "$tmp/poses/"
"$bin" regressor fit --data "$tmp/poses" --samples 4 --holdout 0.25 --iterations 10 --out "$tmp/body.npz" \
  --pairs-out "$tmp/pairs.npz" >"$tmp/fit.txt"
grep -q "^left_shoulder " "$tmp/fit.txt" || { echo "FAIL: no per-keypoint table"; cat "$tmp/fit.txt"; exit 1; }
"$bin" body info "$tmp/body.npz" >"$tmp/info.txt"
grep -q "wholebody65_anatomical" "$tmp/info.txt" || { echo "FAIL: the body lacks the anatomical regressor"; cat "$tmp/info.txt"; exit 1; }
"$bin" regressor fit --pairs "$tmp/pairs.npz" --holdout 0.25 --iterations 5 --out "$tmp/body2.npz" >/dev/null
[ -s "$tmp/body2.npz" ] || { echo "FAIL: regressor fit --pairs wrote nothing"; exit 1; }
echo "ok: detect on the studio and regressor fit"
