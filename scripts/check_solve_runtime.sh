#!/usr/bin/env bash
# ctest solve_runtime: `skelformer solve` without LibTorch (docs/runtime.md).
# - The launcher (the `skelformer` executable) needs no LibTorch, c10 or OpenCV library (readelf's NEEDED list).
# - On the Pose2Sim static trial (triangulated by the LibTorch CLI through the launcher), `solve --backend eigen`
#   and `solve --backend libtorch` write the same keys, and their answers agree: poses within 2e-3 rad per
#   component at the median and 0.05 rad at worst, joints within 1 mm at the median and 5 mm at worst, betas within
#   0.02, the keypoint error per frame within 0.5 mm (rounding, amplified a little by the fits' iterations).
# - The default path (`--backend auto`) is the LibTorch-free one when the default body is cached, and it says so.
# - JSON output holds the same numbers as the npz.
# Usage: scripts/check_solve_runtime.sh SKELFORMER_LAUNCHER SHARED_DATA_DIR. Exit 77 (skip) without the trial.
set -euo pipefail
bin="$1"
demo="$2/pose2sim-demo"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_runtime.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT

if readelf -d "$bin" | grep NEEDED | grep -E 'libtorch|libc10|libopencv'; then
  echo "FAIL: $bin links the libraries above (the launcher must load no LibTorch)"; exit 1
fi
echo "ok: $bin needs no LibTorch"

[ -d "$demo" ] || { echo "SKIP: $demo is absent"; exit 77; }
calib="$demo/S00_Calibration/Calib_qualisys.toml"
pose="$demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial/pose"
"$bin" triangulate --calib "$calib" --keypoints2d "$pose" --layout body25b --out "$tmp/k.npz" 2>/dev/null
"$bin" solve --keypoints "$tmp/k.npz" --out "$tmp/torch.npz" --backend libtorch 2>"$tmp/torch.log"
"$bin" solve --keypoints "$tmp/k.npz" --out "$tmp/eigen.npz" --backend eigen 2>"$tmp/eigen.log" ||
  { cat "$tmp/eigen.log"; echo "FAIL: --backend eigen"; exit 1; }
"$bin" solve --keypoints "$tmp/k.npz" --out "$tmp/auto.json" 2>"$tmp/auto.log"
grep -q "without LibTorch" "$tmp/auto.log" || { cat "$tmp/auto.log"; echo "FAIL: the default path used LibTorch"; exit 1; }
grep -q "without LibTorch" "$tmp/torch.log" && { echo "FAIL: --backend libtorch did not use LibTorch"; exit 1; }

/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
import numpy as np
d = sys.argv[1]
t, e = np.load(f"{d}/torch.npz"), np.load(f"{d}/eigen.npz")
assert sorted(t.files) == sorted(e.files), (sorted(t.files), sorted(e.files))
for k in t.files:
    assert t[k].dtype == e[k].dtype and t[k].shape == e[k].shape, (k, t[k].dtype, e[k].dtype, t[k].shape, e[k].shape)
def close(key, median, worst):
    diff = np.abs(t[key].astype(np.float64) - e[key].astype(np.float64))
    diff = diff[np.isfinite(diff)]
    print(f"{key}: median difference {np.median(diff):.3g}, max {diff.max():.3g}")
    assert np.median(diff) <= median and diff.max() <= worst, key
close("poses", 2e-3, 0.05)
close("joints", 1e-3, 5e-3)
close("trans", 1e-3, 5e-3)
close("betas", 0.02, 0.02)
close("keypoint_error", 5e-4, 5e-4)
assert str(t["gender"]) == str(e["gender"]) and float(t["mocap_framerate"]) == float(e["mocap_framerate"])
j = json.load(open(f"{d}/auto.json"))
assert j["frames"] == e["poses"].shape[0]
assert np.allclose(np.array(j["poses"]), e["poses"], atol=1e-9), "json poses differ from the npz's"
assert np.allclose(np.array(j["joints"]).reshape(e["joints"].shape), e["joints"], atol=1e-6)
print("ok: the LibTorch-free solve agrees with the LibTorch one")
PY
