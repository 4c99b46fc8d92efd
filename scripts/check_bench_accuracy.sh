#!/usr/bin/env bash
# CI check of `skelformer bench accuracy` (ctest bench_accuracy_reduced): the robustness protocol reduced to 50 frames
# of one held-out AIST++ clip, every solver. It checks that the benchmark runs and writes complete,
# plausible tables and plots; its figures are printed, not asserted as results. Exit 77 (skip) without the data.
# Usage: scripts/check_bench_accuracy.sh SKELFORMER_BINARY SHARED_DATA_DIR
set -euo pipefail
bin="$1"
data="$2/aist-smpl"
if [ ! -d "$data" ]; then
  echo "skip: $data is absent"
  exit 77
fi
out="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_bench_accuracy.XXXXXX")"
trap 'rm -rf "$out"' EXIT
"$bin" bench accuracy --data "$data" --clips '*_d03_*' --max-clips 1 --frames 50 --noise 0,50 --occlusion 0.2 \
  --optim-iterations 15 --out "$out"
/usr/bin/python3 - "$out" <<'PY'
import csv, math, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/accuracy.csv")))
solvers = ["transformer", "optim", "optim-temporal", "transformer+refine", "transformer without mirror test"]
conditions = {("noise", 0.0, 0.0), ("noise", 50.0, 0.0), ("occlusion", 0.0, 0.2), ("end effectors", 0.0, 0.0)}
got = {(r["solver"], r["sweep"], float(r["noise_mm"]), float(r["occlusion"])) for r in rows}
want = {(s,) + c for s in solvers for c in conditions}
assert got == want, f"rows: missing {want - got}, unexpected {got - want}"
for r in rows:
    assert int(r["frames"]) == 50, r
    for k in ["mpjpe_mm", "pa_mpjpe_mm", "mpvpe_mm", "pa_mpvpe_mm", "rotation_error_deg", "body_rotation_error_deg"]:
        v = float(r[k])
        assert math.isfinite(v) and 0 < v < 1000, (k, r)
    assert 0 <= float(r["pck150"]) <= 1 and 0 <= float(r["auc"]) <= float(r["pck150"]), r
    # The corrupted input: exact at 0 mm, sqrt(3) * 50 mm on average at 50 mm (chi distribution, 3 axes: 79.8).
    inp = float(r["input_mpjpe_mm"])
    assert (inp == 0) if float(r["noise_mm"]) == 0 else (70 < inp < 90), r
for p in ["accuracy_mpjpe.png", "accuracy_mpvpe.png"]:
    with open(f"{out}/{p}", "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n", p
md = open(f"{out}/accuracy.md").read()
assert "time ratio" in md and md.count("\n| ") >= 25, md
print("bench accuracy (reduced): tables and plots complete")
PY
