#!/usr/bin/env bash
# The bad-input corpus (docs/bad_inputs.md): every command that reads files is run through the real binary on
# broken inputs (missing, empty, truncated, wrong format, NaN/Inf values, wrong shapes, cameras missing or
# mismatched, frame counts that disagree, an unknown layout, zero cameras, an undecodable video, an output folder
# that cannot be written). Each case must
#   - exit with the expected code (1 bad input, 2 usage error; never 0, 3 "unexpected failure" or a signal),
#   - print a message that contains the offending file's path (and, where the case names one, the field),
#   - leave nothing at the requested output path (nor a temporary file beside it).
# The fixtures are made here, in a temporary folder, from small generated data (a 3-frame, 4-camera capture
# projected through data/demo/Calib_qualisys.toml) and, for the BVH cases, 5 frames of a CMU clip from the shared
# data (those cases skip without it). The cases that need the detector models skip when the models folder is empty.
# Prints ok: / FAIL: / SKIP: per case; exits 1 when a case fails.
# Usage: scripts/check_bad_inputs.sh SKELFORMER_BINARY [SHARED_DATA_DIR] [MODELS_DIR]
#   SHARED_DATA_DIR defaults to <repo>/../shared/data, MODELS_DIR to $SKELFORMER_MODELS, else <repo>/models.
# Environment:
#   BAD_INPUTS_FULL=1    also run the extended set: the same readers and checks reached from other commands or
#                        with other values (about twice the cases and the time)
#   BAD_INPUTS_ONLY=RE   run only the cases whose name matches the extended regular expression RE
#   BAD_INPUTS_LIST=1    list the cases (name, set) without running them
#   BAD_INPUTS_JOBS=N    run N cases at a time (default 1: each case is one short single-threaded process)
#   BAD_INPUTS_TSV=FILE  append one tab-separated line per case: name, status, exit code, reason, the error line,
#                        milliseconds
set -uo pipefail
if [ $# -lt 1 ] || [ ! -x "$1" ]; then
  echo "usage: $0 SKELFORMER_BINARY [SHARED_DATA_DIR] [MODELS_DIR]" >&2
  exit 2
fi
bin="$(realpath "$1")"
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${2:-$root/../shared/data}"
models="${3:-${SKELFORMER_MODELS:-$root/models}}"
py=/usr/bin/python3
[ -x "$py" ] || py=python3
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_bad_inputs.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
fx="$tmp/fx"   # fixtures (the inputs)
out="$tmp/out" # one folder per case for its outputs
mkdir -p "$fx" "$out"
export SKELFORMER_THREADS="${SKELFORMER_THREADS:-1}"  # small inputs: one thread is enough and stays polite
start=$(date +%s)
n_more=0

# ---------------------------------------------------------------------------------------------------------------
# Fixtures
# ---------------------------------------------------------------------------------------------------------------
"$py" - "$fx" "$root/data/demo/Calib_qualisys.toml" <<'PY' || { echo "FAIL: could not make the fixtures"; exit 1; }
import json, os, sys, tomllib, zipfile
import numpy as np
fx, calib_path = sys.argv[1], sys.argv[2]
rng = np.random.default_rng(0)
def save(name, **a):
    np.savez(os.path.join(fx, name), **a)
def text(name, s):
    with open(os.path.join(fx, name), "w") as f: f.write(s)

# A standing person in body25b order (metres, z up), 3 frames drifting along x.
P0 = np.array([[-0.022, -0.008, 1.582], [-0.045, -0.03, 1.615], [0.01, -0.03, 1.615], [-0.085, -0.085, 1.60],
               [0.05, -0.085, 1.60], [-0.227, -0.126, 1.407], [0.178, -0.125, 1.407], [-0.361, -0.064, 1.169],
               [0.308, -0.083, 1.166], [-0.509, -0.068, 0.983], [0.449, -0.103, 0.981], [-0.135, -0.081, 0.870],
               [0.076, -0.081, 0.870], [-0.123, -0.091, 0.502], [0.054, -0.091, 0.503], [-0.137, -0.084, 0.118],
               [0.057, -0.083, 0.119], [-0.023, -0.114, 1.487], [0.002, -0.037, 1.708], [-0.117, 0.109, 0.033],
               [-0.161, 0.071, 0.033], [-0.130, -0.118, 0.047], [0.036, 0.109, 0.033], [0.079, 0.072, 0.033],
               [0.046, -0.118, 0.047]])
F, K = 3, 25
X = np.stack([P0 + [0.01 * f, 0, 0] for f in range(F)])

# Calibration (the demo's 4 cameras) and its broken variants.
raw = open(calib_path).read()
text("calib.toml", raw)
cal = tomllib.loads(raw)
cams = [k for k in cal if k != "metadata"]
def rodrigues(r):
    r = np.asarray(r, float); th = np.linalg.norm(r)
    if th < 1e-12: return np.eye(3)
    k = r / th; Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx
def project(c, pts):
    R, t, Km = rodrigues(cal[c]["rotation"]), np.array(cal[c]["translation"]), np.array(cal[c]["matrix"])
    p = pts @ R.T + t
    return np.stack([Km[0, 0] * p[..., 0] / p[..., 2] + Km[0, 2], Km[1, 1] * p[..., 1] / p[..., 2] + Km[1, 2]], -1)
tables = raw.split("\n\n")  # one camera table per paragraph, then [metadata]
def cam_table(i): return [t for t in tables if t.startswith("[" + cams[i] + "]")][0]
meta = [t for t in tables if t.startswith("[metadata]")][0]
text("calib_3cams.toml", "\n\n".join([cam_table(i) for i in range(3)] + [meta]))
text("calib_zero_cameras.toml", meta)
text("calib_truncated.toml", raw[: len(cam_table(0)) + 200])
text("calib_json.toml", json.dumps({"cameras": []}))
text("calib.txt", raw)
renamed = raw
for c, n in zip(cams, ["left", "right", "front", "back"]):
    renamed = renamed.replace("[" + c + "]", "[" + n + "]").replace('"' + c + '"', '"' + n + '"')
text("calib_renamed.toml", renamed)
t1 = cam_table(1)
line = [l for l in t1.splitlines() if l.startswith("matrix")][0]
text("calib_nan.toml", raw.replace(t1, t1.replace(line, "matrix = [ [ nan, 0.0, 534.5], [ 0.0, 1673.8, 963.2], [ 0.0, 0.0, 1.0]]")))
t2 = cam_table(2)
line = [l for l in t2.splitlines() if l.startswith("translation")][0]
text("calib_inf.toml", raw.replace(t2, t2.replace(line, "translation = [ inf, 0.32, 4.35]")))
t0 = cam_table(0)
line = [l for l in t0.splitlines() if l.startswith("matrix")][0]
text("calib_matrix_2x3.toml", raw.replace(t0, t0.replace(line, "matrix = [ [ 1681.2, 0.0, 533.0], [ 0.0, 1681.1, 948.1]]")))
t3 = cam_table(3)
line = [l for l in t3.splitlines() if l.startswith("matrix")][0]
text("calib_no_matrix.toml", raw.replace(t3, t3.replace(line + "\n", "")))

# OpenPose JSON, one folder per camera (Pose2Sim's pose/ layout), and its broken variants.
def person(xy, k=K):
    return {"person_id": [-1], "pose_keypoints_2d": [float(v) for p in xy[:k] for v in (p[0], p[1], 1.0)]}
def write_pose(folder, frames_per_cam=None, edit=None):
    for i, c in enumerate(cams):
        d = os.path.join(fx, folder, "cam%02d_json" % (i + 1)); os.makedirs(d, exist_ok=True)
        for f in range(F if frames_per_cam is None else frames_per_cam[i]):
            doc = {"version": 1.3, "people": [person(project(c, X[f]))]}
            s = json.dumps(doc)
            if edit: s = edit(i, f, doc, s)
            with open(os.path.join(d, "cam%02d_%05d.json" % (i + 1, f)), "w") as fh: fh.write(s)
write_pose("pose")
write_pose("pose_frames_3_3_3_2", frames_per_cam=[3, 3, 3, 2])
write_pose("pose_cam4_empty", frames_per_cam=[3, 3, 3, 0])
write_pose("pose_truncated", edit=lambda i, f, d, s: s[: len(s) // 2] if (i, f) == (1, 1) else s)
write_pose("pose_not_openpose", edit=lambda i, f, d, s: json.dumps([1, 2, 3]) if (i, f) == (2, 0) else s)
write_pose("pose_18_keypoints", edit=lambda i, f, d, s: json.dumps({"version": 1.3, "people": [person(project(cams[i], X[f]), 18)]}) if (i, f) == (0, 2) else s)
def strings(i, f, d, s):
    if (i, f) != (3, 1): return s
    d["people"][0]["pose_keypoints_2d"][4] = "abc"; return json.dumps(d)
write_pose("pose_string_value", edit=strings)
os.makedirs(os.path.join(fx, "pose_empty"))
os.makedirs(os.path.join(fx, "pose_3cams")); [os.symlink(os.path.join(fx, "pose", "cam%02d_json" % (i + 1)), os.path.join(fx, "pose_3cams", "cam%02d_json" % (i + 1))) for i in range(3)]

# The project's 2D npz (all cameras in one file) and broken variants.
kp2 = np.zeros((4, F, 1, K, 3), np.float32)
for i, c in enumerate(cams): kp2[i, :, 0, :, :2] = project(c, X) + 0.5; kp2[i, :, 0, :, 2] = 1
names2 = np.array(["cam01", "cam02", "cam03", "cam04"])
save("kp2d.npz", keypoints2d=kp2, camera_names=names2, layout=np.array("body25b"), fps=np.array(30.0))
save("kp2d_no_person_axis.npz", keypoints2d=kp2[:, :, 0], camera_names=names2, layout=np.array("body25b"), fps=np.array(30.0))
save("kp2d_3_names.npz", keypoints2d=kp2, camera_names=names2[:3], layout=np.array("body25b"), fps=np.array(30.0))
# The valid npz with a byte of its keypoints changed late in the array: the streamed read triangulates every frame
# and only the CRC check after the last block finds it (nothing may be written).
data = bytearray(open(os.path.join(fx, "kp2d.npz"), "rb").read())
with zipfile.ZipFile(os.path.join(fx, "kp2d.npz")) as z:
    info = z.getinfo("keypoints2d.npy")
start = info.header_offset + 30 + int.from_bytes(data[info.header_offset + 26:info.header_offset + 28], "little") + \
    int.from_bytes(data[info.header_offset + 28:info.header_offset + 30], "little")
data[start + info.file_size - 6] ^= 0x01  # a float of the last camera's last frame: still a valid number
open(os.path.join(fx, "kp2d_crc.npz"), "wb").write(bytes(data))

# 3D keypoints npz (solve's input) and broken variants.
conf = np.ones((F, K), np.float32)
def k3(name, kp=X.astype(np.float32), cf=conf, layout="body25b", fps=30.0, drop=()):
    a = dict(keypoints=kp, confidence=cf, layout=np.array(layout), fps=np.array(fps))
    for d in drop: a.pop(d)
    save(name, **a)
k3("k3.npz")
bad = X.astype(np.float32).copy(); bad[1, 5, 0] = np.nan; k3("k3_nan.npz", kp=bad)
bad = X.astype(np.float32).copy(); bad[2, 9, 2] = np.inf; k3("k3_inf.npz", kp=bad)
bad = conf.copy(); bad[0, 3] = np.nan; k3("k3_nan_confidence.npz", cf=bad)
k3("k3_xy_only.npz", kp=X[:, :, :2].astype(np.float32))
k3("k3_confidence_shape.npz", cf=conf[:, :24])
k3("k3_no_keypoints.npz", drop=("keypoints",))
k3("k3_unknown_layout.npz", layout="body99")
k3("k3_17_for_body25b.npz", kp=X[:, :17].astype(np.float32), cf=conf[:, :17])
k3("k3_zero_frames.npz", kp=np.zeros((0, K, 3), np.float32), cf=np.zeros((0, K), np.float32))
k3("k3_confidence_zero.npz", cf=np.zeros((F, K), np.float32))
k3("k3_fps_nan.npz", fps=np.nan)
data = open(os.path.join(fx, "k3.npz"), "rb").read()
open(os.path.join(fx, "k3_truncated.npz"), "wb").write(data[: len(data) // 2])
open(os.path.join(fx, "empty.npz"), "wb").close()
text("not_npz.npz", json.dumps({"keypoints": [[0, 0, 0]]}))

# IK result / AMASS-layout npz (export, body pose, render, refit, train, pose-prior) and broken variants.
poses = rng.normal(0, 0.15, (F, 156)); trans = np.tile([0.0, 0.0, 0.9], (F, 1)); betas = np.zeros(16)
def res(name, p=poses, t=trans, b=betas, fps=30.0, drop=()):
    a = dict(poses=p, trans=t, betas=b, mocap_framerate=np.array(fps), gender=np.array("neutral"))
    for d in drop: a.pop(d)
    save(name, **a)
res("res.npz")
bad = poses.copy(); bad[1, 10] = np.nan; res("res_nan_poses.npz", p=bad)
bad = trans.copy(); bad[2, 1] = np.inf; res("res_inf_trans.npz", t=bad)
res("res_poses_100.npz", p=poses[:, :100])
res("res_trans_2_frames.npz", t=trans[:2])
res("res_no_poses.npz", drop=("poses",))
res("res_fps_nan.npz", fps=np.nan)
res("res_zero_frames.npz", p=np.zeros((0, 156)), t=np.zeros((0, 3)))
res("res_betas_3d.npz", b=np.zeros((2, 3, 4)))
data = open(os.path.join(fx, "res.npz"), "rb").read()
open(os.path.join(fx, "res_truncated.npz"), "wb").write(data[: len(data) // 2])
for d in ("amass_nan", "amass_junk", "amass_empty"): os.makedirs(os.path.join(fx, d))
bad = poses.copy(); bad[0, 40] = np.nan; res("amass_nan/clip.npz", p=bad)
text("amass_junk/clip.npz", "not an npz")
os.makedirs(os.path.join(fx, "amass_good_then_bad"))
res("amass_good_then_bad/a_good.npz"); res("amass_good_then_bad/b_nan.npz", p=bad)

# A small SMPL+H-layout body model and broken variants (V = 64; validation does not care about the size).
parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 22, 23, 20, 25, 26, 20, 28,
           29, 20, 31, 32, 20, 34, 35, 21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50]
V, J = 64, 52
def body(name, **over):
    w = np.zeros((V, J), np.float32); w[np.arange(V), np.arange(V) % J] = 1
    jr = np.zeros((J, V), np.float32); jr[np.arange(V) % J, np.arange(V)] = 1; jr /= jr.sum(1, keepdims=True)
    a = dict(v_template=rng.normal(0, 0.3, (V, 3)).astype(np.float32), shapedirs=np.zeros((V, 3, 16), np.float32),
             posedirs=np.zeros((V, 3, 9 * (J - 1)), np.float32), J_regressor=jr, weights=w,
             kintree_table=np.array([parents, list(range(J))], np.int64),
             f=rng.integers(0, V, (40, 3)).astype(np.uint32), gender=np.array("neutral"))
    for k, v in over.items():
        if v is None: a.pop(k)
        else: a[k] = v
    save(name, **a)
body("body.npz")
vt = rng.normal(0, 0.3, (V, 3)).astype(np.float32); vt[7, 1] = np.nan; body("body_nan.npz", v_template=vt)
w = np.zeros((V, 50), np.float32); w[:, 0] = 1; body("body_50_joints.npz", weights=w)
body("body_faces_out_of_range.npz", f=np.array([[0, 1, 2], [3, 4, 64]], np.uint32))
body("body_no_faces.npz", f=None)
kt = np.array([parents, list(range(J))], np.int64); kt[0, 5] = 30; body("body_parent_after_child.npz", kintree_table=kt)
data = open(os.path.join(fx, "body.npz"), "rb").read()
open(os.path.join(fx, "body_truncated.npz"), "wb").write(data[: len(data) // 2])

# Files that are not what they claim to be.
text("not_a_video.mp4", "this is text, not a video\n")
open(os.path.join(fx, "empty.mp4"), "wb").close()
open(os.path.join(fx, "empty.toml"), "wb").close()
open(os.path.join(fx, "empty.bvh"), "wb").close()
text("blocker", "a file where the output folder should be\n")
text("bad_config.json", "{\"d_model\": \"wide\", ")
text("one_joint.bvh", "HIERARCHY\nROOT Root\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition "
     "Zrotation Yrotation Xrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 2\n"
     "Frame Time: 0.0333333\n0 0 0 0 0 0\n0 0 0 0 0 0\n")
PY

# Five frames of a CMU clip (frame 0 is the T-pose that bvh2amass drops) and broken variants.
cmu="$shared/cmu-bvh/01_01.bvh"
have_bvh=0
if [ -f "$cmu" ]; then
  have_bvh=1
  "$py" - "$fx" "$cmu" <<'PY'
import os, sys
fx, src = sys.argv[1:]
lines = open(src).read().split("\n")
m = lines.index("MOTION")
head, rows = lines[:m + 1], lines[m + 3 : m + 8]
def w(name, frames, body, frame_time="Frame Time: .0083333"):
    open(os.path.join(fx, name), "w").write("\n".join(head + ["Frames: %s" % frames, frame_time] + body) + "\n")
w("clip.bvh", 5, rows)
w("clip_frames_disagree.bvh", 9, rows)
w("clip_zero_frames.bvh", 0, [])
nan_row = rows[2].split(); nan_row[4] = "nan"; nan_row = " ".join(nan_row)
w("clip_nan.bvh", 5, rows[:2] + [nan_row] + rows[3:])
w("clip_short_row.bvh", 5, rows[:3] + [" ".join(rows[3].split()[:-4])] + rows[4:])
full = "\n".join(head + ["Frames: 5", "Frame Time: .0083333"] + rows) + "\n"
open(os.path.join(fx, "clip_truncated.bvh"), "w").write(full[: len(full) // 3])
os.makedirs(os.path.join(fx, "bvh_empty"))
os.makedirs(os.path.join(fx, "bvh_good_then_bad"))
w("bvh_good_then_bad/a_good.bvh", 5, rows)
w("bvh_good_then_bad/b_nan.bvh", 5, rows[:2] + [nan_row] + rows[3:])
PY
fi

# ---------------------------------------------------------------------------------------------------------------
# The check
# ---------------------------------------------------------------------------------------------------------------
# selected NAME: whether case NAME runs (BAD_INPUTS_ONLY; X=1 marks a case of the extended set, BAD_INPUTS_FULL=1).
selected() {
  if [ -n "${BAD_INPUTS_ONLY:-}" ] && ! [[ "$1" =~ $BAD_INPUTS_ONLY ]]; then return 1; fi
  if [ -n "${BAD_INPUTS_LIST:-}" ]; then
    if [ "${X:-0}" = 1 ]; then echo "$1 extended"; else echo "$1 default"; fi
    return 1
  fi
  if [ "${X:-0}" = 1 ] && [ "${BAD_INPUTS_FULL:-0}" != 1 ]; then n_more=$((n_more + 1)); return 1; fi
  return 0
}
# nc NAME: a new case; its outputs go under $c (an empty folder, made when the case runs).
nc() {
  name="$1"
  c="$out/$name"
}
# launch FUNC ARGS...: runs one case; its report goes to $cur.txt (and $cur.tsv), printed now or, with
# BAD_INPUTS_JOBS=N > 1 (N cases at a time), at the end in order.
jobs_max="${BAD_INPUTS_JOBS:-1}"
res="$tmp/results"
mkdir -p "$res"
seq=0
launch() {
  mkdir -p "$c"
  seq=$((seq + 1))
  cur="$(printf '%s/%04d' "$res" "$seq")"
  if [ "$jobs_max" -gt 1 ]; then
    while [ "$(jobs -rp | wc -l)" -ge "$jobs_max" ]; do wait -n; done
    "$@" >"$cur.txt" &
  else
    "$@" >"$cur.txt"
    cat "$cur.txt"
  fi
}
# run_bin ARGS...: sets output, rc and ms (wall time) for `skelformer ARGS`.
run_bin() {
  local t0=${EPOCHREALTIME/./}
  output="$(timeout 120 "$bin" "$@" 2>&1 </dev/null | tr '\r' '\n')"  # progress bars redraw with \r
  rc=$?  # the binary's status (pipefail; tr succeeds)
  ms=$(((${EPOCHREALTIME/./} - t0) / 1000))
}
# tail_of OUTPUT: its first warnings and errors, then its last 3 lines (no blank lines, no LibTorch stack frames).
tail_of() {
  local clean
  clean="$(grep -v -e '^\s*$' -e '^frame #' -e '^Exception raised from' <<<"$1" | cut -c1-300)"
  { grep -E '^\[(warning|error)\]' <<<"$clean" | head -3; tail -3 <<<"$clean"; } | awk '!seen[$0]++'
}
# t CODES [-o PATH]... [-m TEXT]... -- ARGS...: run `skelformer ARGS` for case $name.
#   CODES: the accepted exit codes, comma-separated (1 bad input; 1,2 where a usage error is as good).
#   -o PATH: must not exist afterwards (for a folder: must hold no file); -m TEXT: must appear in stdout/stderr
#   (ignoring case).
#   Afterwards nothing named *.tmp* may be left in $c.
t() {
  local codes="$1"
  shift
  must_not=()
  texts=()
  while [ "$1" != "--" ]; do
    case "$1" in
      -o) must_not+=("$2"); shift 2 ;;
      -m) texts+=("$2"); shift 2 ;;
      *) echo "t: bad argument '$1'" >&2; exit 2 ;;
    esac
  done
  shift
  selected "$name" || return 0
  launch t_run "$codes" "$@"
}
t_run() {
  local codes="$1"
  shift
  local output rc ms
  run_bin "$@"
  local -a why=()
  if [ "$rc" = 0 ]; then why+=("exit 0 (accepted the bad input)")
  elif [ "$rc" = 124 ]; then why+=("timed out after 120 s")
  elif [ "$rc" -gt 128 ]; then why+=("killed by signal $((rc - 128)) (crash)")
  elif [ "$rc" = 3 ]; then why+=("exit 3 (unexpected failure: an uncaught non-skelformer exception)")
  elif [[ ",$codes," != *",$rc,"* ]]; then why+=("exit $rc, expected $codes")
  fi
  local x
  for x in "${texts[@]}"; do
    grep -qiF -- "$x" <<<"$output" || why+=("the message lacks '$x'")
  done
  for x in "${must_not[@]}"; do
    if [ -d "$x" ]; then
      [ -z "$(find "$x" -type f -print -quit)" ] ||
        why+=("left files in $x: $(cd "$x" && find . -type f | sed 's|^\./||' | sort | head -5 | paste -sd' ')")
    elif [ -e "$x" ]; then
      why+=("left $x")
    fi
  done
  local leftovers
  leftovers="$(find "$c" -name '*.tmp*' | head -3 | paste -sd' ')"
  [ -z "$leftovers" ] || why+=("left temporary files: $leftovers")
  local last  # the error line (else the last line), for the TSV
  last="$(grep -m1 '^\[error\]' <<<"$output" | cut -c1-300)"
  [ -n "$last" ] || last="$(grep -v '^\s*$' <<<"$output" | tail -1 | cut -c1-300)"
  if [ ${#why[@]} = 0 ]; then
    echo "ok: $name (exit $rc)"
    printf '%s\tok\t%s\t\t%s\t%s\n' "$name" "$rc" "$last" "$ms" >"$cur.tsv"
  else
    local reason
    reason="$(printf '%s; ' "${why[@]}")"
    reason="${reason%; }"
    echo "FAIL: $name: $reason"
    echo "      skelformer $*"
    sed 's/^/      | /' <<<"$(tail_of "$output")"
    printf '%s\tFAIL\t%s\t%s\t%s\t%s\n' "$name" "$rc" "$reason" "$last" "$ms" >"$cur.tsv"
  fi
}
skip() {  # skip NAME REASON
  selected "$1" || return 0
  launch skip_run "$1" "$2"
}
skip_run() {
  echo "SKIP: $1: $2"
  printf '%s\tSKIP\t\t%s\t\t\n' "$1" "$2" >"$cur.tsv"
}
# good NAME ARGS...: a valid run the bad cases are variants of (so a case fails for its own reason).
good() {
  name="$1"
  shift
  selected "$name" || return 0
  launch good_run "$@"
}
good_run() {
  local output rc ms
  run_bin "$@"
  if [ "$rc" = 0 ]; then
    echo "ok: $name (the valid input, exit 0)"
    printf '%s\tok\t0\t\tvalid input\t%s\n' "$name" "$ms" >"$cur.tsv"
  else
    echo "FAIL: $name: the valid fixture fails (exit $rc), so the cases built on it prove nothing"
    echo "      skelformer $*"
    sed 's/^/      | /' <<<"$(tail_of "$output")"
    printf '%s\tFAIL\t%s\tvalid fixture fails\t\t%s\n' "$name" "$rc" "$ms" >"$cur.tsv"
  fi
}

cal="$fx/calib.toml"
pose="$fx/pose"
unwritable="$fx/blocker/sub"  # its parent is a regular file: nothing can be created there, even by root
demo_videos=("$root/data/demo/cam01.mp4" "$root/data/demo/cam02.mp4" "$root/data/demo/cam03.mp4")
have_models=0
[ -z "$(ls -A "$models" 2>/dev/null)" ] || have_models=1
no_models="no detector models in $models (scripts/fetch_models.sh)"
# A case prefixed with X=1 belongs to the extended set (BAD_INPUTS_FULL=1): the same reader or check as a default
# case reached another way.

# --- solve: 3D keypoints npz -> IK results ----------------------------------------------------------------------
nc solve_valid; good solve_valid solve --keypoints "$fx/k3.npz" --out "$c/r.npz" --pose-iterations 0
s() {  # s CASE FIXTURE [FIELD]: solve on a broken keypoints file
  nc "solve_$1"
  local -a m=(-m "$fx/$2")
  [ -z "${3:-}" ] || m+=(-m "$3")
  t 1 -o "$c/r.npz" "${m[@]}" -- solve --keypoints "$fx/$2" --out "$c/r.npz"
}
s missing_file none.npz
X=1 s empty_file empty.npz
s truncated k3_truncated.npz
X=1 s wrong_format not_npz.npz
s nan_keypoints k3_nan.npz keypoints
X=1 s inf_keypoints k3_inf.npz keypoints
X=1 s nan_confidence k3_nan_confidence.npz confidence
s keypoints_not_3d k3_xy_only.npz keypoints
X=1 s confidence_shape k3_confidence_shape.npz confidence
X=1 s no_keypoints_member k3_no_keypoints.npz keypoints
s unknown_layout k3_unknown_layout.npz layout
s keypoint_count_vs_layout k3_17_for_body25b.npz layout
s zero_frames k3_zero_frames.npz frames
s all_confidence_zero k3_confidence_zero.npz confidence
X=1 s fps_nan k3_fps_nan.npz fps
nc solve_unwritable_out
t 1 -m "$unwritable/r.npz" -- solve --keypoints "$fx/k3.npz" --out "$unwritable/r.npz"
nc solve_out_folder_missing
X=1 t 1 -o "$c/no" -m "$c/no/such/folder/r.npz" -- solve --keypoints "$fx/k3.npz" --out "$c/no/such/folder/r.npz"
nc solve_weights_not_weights
t 1 -o "$c/r.npz" -m "$fx/not_npz.npz" -- solve --keypoints "$fx/k3.npz" --weights "$fx/not_npz.npz" --out "$c/r.npz"
nc upgrade_weights_missing
X=1 t 1 -o "$c/u.npz" -m "$fx/missing.pt" -- data upgrade-weights "$fx/missing.pt" --out "$c/u.npz"
nc upgrade_weights_not_an_archive
X=1 t 1 -o "$c/u.npz" -m "$fx/not_npz.npz" -- data upgrade-weights "$fx/not_npz.npz" --out "$c/u.npz"
nc solve_body_nan
X=1 t 1 -o "$c/r.npz" -m "$fx/body_nan.npz" -m v_template -- solve --keypoints "$fx/k3.npz" --body "$fx/body_nan.npz" --out "$c/r.npz"

# --- triangulate: calibration + 2D keypoints -> 3D keypoints -----------------------------------------------------
nc triangulate_valid; good triangulate_valid triangulate --calib "$cal" --keypoints2d "$pose" --layout body25b --out "$c/k.npz"
nc triangulate_valid_npz; X=1 good triangulate_valid_npz triangulate --calib "$cal" --keypoints2d "$fx/kp2d.npz" --layout body25b --out "$c/k.npz"
tc() {  # tc CASE CALIB [TEXT]...: triangulate with a broken calibration
  nc "triangulate_calib_$1"
  local f="$fx/$2"
  shift 2
  local -a m=(-m "$f")
  for x in "$@"; do m+=(-m "$x"); done
  t 1 -o "$c/k.npz" "${m[@]}" -- triangulate --calib "$f" --keypoints2d "$pose" --layout body25b --out "$c/k.npz"
}
tc missing_file none.toml
X=1 tc empty_file empty.toml
tc truncated calib_truncated.toml
X=1 tc wrong_format calib_json.toml
X=1 tc unknown_extension calib.txt
tc nan_matrix calib_nan.toml cam_02 matrix
X=1 tc inf_translation calib_inf.toml cam_03 translation
X=1 tc matrix_2x3 calib_matrix_2x3.toml cam_01 matrix
X=1 tc no_matrix calib_no_matrix.toml cam_04 matrix
tc zero_cameras calib_zero_cameras.toml
tc camera_missing calib_3cams.toml "$pose"
tc camera_names_mismatch calib_renamed.toml "$pose"
tk() {  # tk CASE SOURCE [TEXT]...: triangulate with broken 2D keypoints
  nc "triangulate_2d_$1"
  local f="$fx/$2"
  shift 2
  local -a m=()
  for x in "$@"; do m+=(-m "$x"); done
  t 1 -o "$c/k.npz" "${m[@]}" -- triangulate --calib "$cal" --keypoints2d "$f" --layout body25b --out "$c/k.npz"
}
X=1 tk missing_folder none "$fx/none"
tk empty_folder pose_empty "$fx/pose_empty"
tk camera_folder_missing pose_3cams "$cal" "$fx/pose_3cams"
tk one_camera_empty pose_cam4_empty "$fx/pose_cam4_empty/cam04_json"
tk truncated_json pose_truncated "$fx/pose_truncated/cam02_json/cam02_00001.json"
X=1 tk not_openpose_json pose_not_openpose "$fx/pose_not_openpose/cam03_json/cam03_00000.json" people
tk wrong_keypoint_count pose_18_keypoints "$fx/pose_18_keypoints/cam01_json/cam01_00002.json" pose_keypoints_2d 75
tk string_in_keypoints pose_string_value "$fx/pose_string_value/cam04_json/cam04_00001.json" pose_keypoints_2d
X=1 tk npz_wrong_shape kp2d_no_person_axis.npz "$fx/kp2d_no_person_axis.npz" keypoints2d
X=1 tk npz_camera_names_count kp2d_3_names.npz "$fx/kp2d_3_names.npz" camera_names
X=1 tk npz_empty_file empty.npz "$fx/empty.npz"
tk npz_corrupt_late kp2d_crc.npz "$fx/kp2d_crc.npz" "CRC mismatch"
nc triangulate_2d_frame_counts_disagree_strict
t 1 -o "$c/k.npz" -m "$fx/pose_frames_3_3_3_2/cam04_json" -m frames -- triangulate --calib "$cal" --keypoints2d "$fx/pose_frames_3_3_3_2" --layout body25b --strict-frames --out "$c/k.npz"
nc triangulate_unknown_layout
t 1,2 -o "$c/k.npz" -m body99 -m "known layouts" -- triangulate --calib "$cal" --keypoints2d "$pose" --layout body99 --out "$c/k.npz"
nc triangulate_layout_mismatch
X=1 t 1 -o "$c/k.npz" -m "$fx/pose/cam01_json" -m pose_keypoints_2d -m 51 -- triangulate --calib "$cal" --keypoints2d "$pose" --layout coco17 --out "$c/k.npz"
nc triangulate_unwritable_out
t 1 -m "$unwritable/k.npz" -- triangulate --calib "$cal" --keypoints2d "$pose" --layout body25b --out "$unwritable/k.npz"
nc triangulate_unwritable_trc
X=1 t 1 -m "$unwritable/k.trc" -- triangulate --calib "$cal" --keypoints2d "$pose" --layout body25b --out "$unwritable/k.trc"
nc triangulate_out_extension
X=1 t 1,2 -o "$c/k.txt" -m "$c/k.txt" -m "--out" -- triangulate --calib "$cal" --keypoints2d "$pose" --layout body25b --out "$c/k.txt"

# --- export: IK results npz -> BVH / glb / TRC / OBJ -----------------------------------------------------------
nc export_valid; good export_valid export --result "$fx/res.npz" --format bvh --out "$c/m.bvh"
e() {  # e CASE FIXTURE FORMAT [FIELD]: export a broken result
  nc "export_$1"
  local o="$c/m.$3"
  [ "$3" != obj ] || o="$c/objs"
  local -a m=(-m "$fx/$2")
  [ -z "${4:-}" ] || m+=(-m "$4")
  t 1 -o "$o" "${m[@]}" -- export --result "$fx/$2" --format "$3" --out "$o"
}
X=1 e missing_file none.npz bvh
X=1 e empty_file empty.npz bvh
X=1 e truncated res_truncated.npz bvh
e wrong_format k3.npz bvh poses
e nan_poses res_nan_poses.npz bvh poses
e inf_trans res_inf_trans.npz bvh trans
X=1 e poses_width res_poses_100.npz bvh poses
e trans_frame_count res_trans_2_frames.npz bvh trans
X=1 e no_poses_member res_no_poses.npz bvh poses
X=1 e fps_nan res_fps_nan.npz bvh mocap_framerate
e zero_frames res_zero_frames.npz bvh frames
X=1 e betas_shape res_betas_3d.npz bvh betas
X=1 e glb_nan_poses res_nan_poses.npz glb poses
X=1 e trc_nan_poses res_nan_poses.npz trc poses
X=1 e obj_nan_poses res_nan_poses.npz obj poses
X=1 e obj_zero_frames res_zero_frames.npz obj frames
nc export_trc_unknown_layout
X=1 t 1,2 -o "$c/m.trc" -m body99 -- export --result "$fx/res.npz" --format trc --layout body99 --out "$c/m.trc"
nc export_body_faces_out_of_range
X=1 t 1 -o "$c/m.glb" -m "$fx/body_faces_out_of_range.npz" -m faces -- export --result "$fx/res.npz" --format glb --body "$fx/body_faces_out_of_range.npz" --out "$c/m.glb"
for f in bvh glb trc; do
  nc "export_unwritable_$f"
  X=1 t 1 -m "$unwritable/m.$f" -- export --result "$fx/res.npz" --format $f --out "$unwritable/m.$f"
done
nc export_unwritable_obj
t 1 -m "$unwritable/objs" -- export --result "$fx/res.npz" --format obj --out "$unwritable/objs"

# --- capture: the whole pipeline -------------------------------------------------------------------------------
final=(keypoints3d.npz keypoints3d.trc motion.npz motion.bvh motion.glb summary.json)
cap() {  # cap CASE CODES STAGE TEXT... -- ARGS: capture into $c/run. STAGE is the stage that should fail:
  # read (calibration, 2D files, layout: then neither keypoints3d.* nor any later output may exist) or solve (the
  # weights: the triangulation's complete keypoints3d.* may stay, docs/capture.md; motion.* and summary.json not).
  nc "capture_$1"
  local codes="$2" stage="$3"
  shift 3
  local -a m=() o=() forbid=("${final[@]}")
  [ "$stage" != solve ] || forbid=(motion.npz motion.bvh motion.glb summary.json)
  while [ "$1" != "--" ]; do m+=(-m "$1"); shift; done
  shift
  for f in "${forbid[@]}"; do o+=(-o "$c/run/$f"); done
  t "$codes" "${o[@]}" "${m[@]}" -- capture --out "$c/run" --no-filter "$@"
}
nc capture_valid; good capture_valid capture --out "$c/run" --calib "$cal" --keypoints2d "$pose" --layout body25b --fps 30 --min-keypoints 1 --legs-optional --max-fit-error 10
X=1 cap calib_missing 1 read "$fx/none.toml" -- --calib "$fx/none.toml" --keypoints2d "$pose" --layout body25b
X=1 cap calib_nan 1 read "$fx/calib_nan.toml" matrix -- --calib "$fx/calib_nan.toml" --keypoints2d "$pose" --layout body25b
X=1 cap zero_cameras 1 read "$fx/calib_zero_cameras.toml" -- --calib "$fx/calib_zero_cameras.toml" --keypoints2d "$pose" --layout body25b
cap camera_missing 1 read "$fx/calib_3cams.toml" -- --calib "$fx/calib_3cams.toml" --keypoints2d "$pose" --layout body25b
X=1 cap keypoints2d_missing 1 read "$fx/none" -- --calib "$cal" --keypoints2d "$fx/none" --layout body25b
X=1 cap truncated_json 1 read "$fx/pose_truncated/cam02_json/cam02_00001.json" -- --calib "$cal" --keypoints2d "$fx/pose_truncated" --layout body25b
X=1 cap unknown_layout 1,2 read body99 "known layouts" -- --calib "$cal" --keypoints2d "$pose" --layout body99
X=1 cap weights_not_weights 1 solve "$fx/not_npz.npz" -- --calib "$cal" --keypoints2d "$pose" --layout body25b --weights "$fx/not_npz.npz"
nc capture_unwritable_out
t 1 -m "$unwritable/run" -- capture --calib "$cal" --keypoints2d "$pose" --layout body25b --out "$unwritable/run"
X=1 cap from_triangulate_empty_folder 1 read keypoints2d.npz -- --calib "$cal" --from triangulate
mkdir -p "$out/capture_from_solve_nan_keypoints3d/run"
cp "$fx/k3_nan.npz" "$out/capture_from_solve_nan_keypoints3d/run/keypoints3d.npz"
nc capture_from_solve_nan_keypoints3d
X=1 t 1 -o "$c/run/motion.npz" -o "$c/run/motion.bvh" -o "$c/run/summary.json" -m "$c/run/keypoints3d.npz" -m keypoints -- capture --out "$c/run" --calib "$cal" --from solve
mkdir -p "$out/capture_from_export_truncated_motion/run"
cp "$fx/k3.npz" "$out/capture_from_export_truncated_motion/run/keypoints3d.npz"
cp "$fx/res_truncated.npz" "$out/capture_from_export_truncated_motion/run/motion.npz"
nc capture_from_export_truncated_motion
t 1 -o "$c/run/motion.bvh" -o "$c/run/motion.glb" -o "$c/run/summary.json" -m "$c/run/motion.npz" -- capture --out "$c/run" --calib "$cal" --from export
if [ "$have_models" = 1 ]; then
  cap video_undecodable 1 read "$fx/not_a_video.mp4" -- --calib "$cal" --models "$models" --frames 2 --videos "${demo_videos[@]}" "$fx/not_a_video.mp4"
  X=1 cap video_missing 1 read "$fx/none.mp4" -- --calib "$cal" --models "$models" --frames 2 --videos "${demo_videos[@]}" "$fx/none.mp4"
  cap videos_vs_cameras 1 read "$cal" -- --calib "$cal" --models "$models" --frames 2 --videos "${demo_videos[@]}"
else
  skip capture_video_undecodable "$no_models"
  X=1 skip capture_video_missing "$no_models"
  skip capture_videos_vs_cameras "$no_models"
fi

# --- detect: videos -> 2D keypoints ----------------------------------------------------------------------------
nc detect_models_missing
t 1 -o "$c/det" -m "$fx/no_models" -- detect --videos "$root/data/demo/cam01.mp4" --models "$fx/no_models" --out "$c/det"
head -c 20000 "$root/data/demo/cam01.mp4" >"$fx/truncated.mp4"
mkdir -p "$fx/no_images"
d() {  # d CASE VIDEO: detect on one broken video
  nc "detect_$1"
  if [ "$have_models" = 1 ]; then
    t 1 -o "$c/det" -m "$2" -- detect --videos "$2" --models "$models" --frames 2 --out "$c/det"
  else
    skip "detect_$1" "$no_models"
  fi
}
X=1 d video_missing "$fx/none.mp4"
X=1 d video_empty_file "$fx/empty.mp4"
d video_not_a_video "$fx/not_a_video.mp4"
X=1 d video_truncated "$fx/truncated.mp4"
X=1 d image_folder_empty "$fx/no_images"
if [ "$have_models" = 1 ]; then
  nc detect_compare_count
  X=1 t 1 -o "$c/det" -m "--compare" -- detect --videos "$root/data/demo/cam01.mp4" --compare "$pose/cam01_json" "$pose/cam02_json" --models "$models" --frames 2 --out "$c/det"
  nc detect_unwritable_out
  t 1 -m "$unwritable/det" -- detect --videos "$root/data/demo/cam01.mp4" --models "$models" --frames 2 --out "$unwritable/det"
else
  X=1 skip detect_compare_count "$no_models"
  skip detect_unwritable_out "$no_models"
fi

# --- data bvh2amass: BVH -> AMASS npz --------------------------------------------------------------------------
b() {  # b CASE INPUT [FIELD]...: bvh2amass on a broken BVH into one npz
  nc "bvh2amass_$1"
  local f="$2"
  shift 2
  local -a m=(-m "$f")
  for x in "$@"; do m+=(-m "$x"); done
  if [ "$have_bvh" = 1 ]; then
    t 1 -o "$c/clip.npz" "${m[@]}" -- data bvh2amass "$f" --out "$c/clip.npz"
  else
    skip "$name" "$cmu is absent"
  fi
}
if [ "$have_bvh" = 1 ]; then
  nc bvh2amass_valid; good bvh2amass_valid data bvh2amass "$fx/clip.bvh" --out "$c/clip.npz"
fi
X=1 b missing_file "$fx/none.bvh"
X=1 b empty_file "$fx/empty.bvh"
b truncated "$fx/clip_truncated.bvh"
X=1 b wrong_format "$fx/k3.npz"
b nan_value "$fx/clip_nan.bvh"
b frame_count_disagrees "$fx/clip_frames_disagree.bvh" Frames
X=1 b short_row "$fx/clip_short_row.bvh"
b zero_frames "$fx/clip_zero_frames.bvh" Frames
b unknown_skeleton "$fx/one_joint.bvh"
b empty_folder "$fx/bvh_empty"
nc bvh2amass_second_clip_bad
if [ "$have_bvh" = 1 ]; then
  t 1 -o "$c/clips" -m "$fx/bvh_good_then_bad/b_nan.bvh" -- data bvh2amass "$fx/bvh_good_then_bad" --out "$c/clips"
  nc bvh2amass_unwritable_out
  X=1 t 1 -m "$unwritable/clip.npz" -- data bvh2amass "$fx/clip.bvh" --out "$unwritable/clip.npz"
  nc bvh2amass_unwritable_folder
  t 1 -m "$unwritable/clips" -- data bvh2amass "$fx/bvh_good_then_bad/a_good.bvh" "$fx/clip.bvh" --out "$unwritable/clips"
else
  skip bvh2amass_second_clip_bad "$cmu is absent"
  X=1 skip bvh2amass_unwritable_out "$cmu is absent"
  skip bvh2amass_unwritable_folder "$cmu is absent"
fi

# --- data refit / pose-prior, train --data: motion clips in -------------------------------------------------------
nc refit_missing_input;  X=1 t 1 -o "$c/refit" -m "$fx/none.npz" -- data refit "$fx/none.npz" --out "$c/refit"
nc refit_not_npz;        X=1 t 1 -o "$c/refit" -m "$fx/amass_junk/clip.npz" -- data refit "$fx/amass_junk" --out "$c/refit"
nc refit_nan_poses;      X=1 t 1 -o "$c/refit" -m "$fx/amass_nan/clip.npz" -m poses -- data refit "$fx/amass_nan" --out "$c/refit"
nc refit_zero_frames;    t 1 -o "$c/refit" -m "$fx/res_zero_frames.npz" -- data refit "$fx/res_zero_frames.npz" --out "$c/refit"
nc refit_second_clip_bad; t 1 -o "$c/refit" -m "$fx/amass_good_then_bad/b_nan.npz" -- data refit "$fx/amass_good_then_bad" --out "$c/refit"
nc refit_out_is_a_file;  X=1 t 1 -m "$fx/blocker" -- data refit "$fx/res.npz" --out "$fx/blocker"
nc refit_unwritable_out; t 1 -m "$unwritable/refit" -- data refit "$fx/res.npz" --out "$unwritable/refit"
nc pose_prior_missing_input; X=1 t 1 -o "$c/prior.npz" -m "$fx/none.npz" -- data pose-prior "$fx/none.npz" --out "$c/prior.npz"
nc pose_prior_not_npz;   X=1 t 1 -o "$c/prior.npz" -m "$fx/amass_junk/clip.npz" -- data pose-prior "$fx/amass_junk" --out "$c/prior.npz"
nc pose_prior_nan_poses; X=1 t 1 -o "$c/prior.npz" -m "$fx/amass_nan/clip.npz" -m poses -- data pose-prior "$fx/amass_nan" --out "$c/prior.npz"
nc pose_prior_empty_folder; t 1 -o "$c/prior.npz" -m "$fx/amass_empty" -- data pose-prior "$fx/amass_empty" --out "$c/prior.npz"
nc pose_prior_unwritable_out; X=1 t 1 -m "$unwritable/prior.npz" -- data pose-prior "$fx/res.npz" --samples 100 --iterations 2 --components 2 --out "$unwritable/prior.npz"
tr_args=(--iterations 1 --batch 8 --validate-every 1000 --checkpoint-every 1000 --validation-frames 8 --time-limit 20)
nc train_missing_data;   X=1 t 1 -o "$c/run" -m "$fx/none" -- train --data "$fx/none" --out "$c/run" "${tr_args[@]}"
nc train_empty_folder;   t 1 -o "$c/run" -m "$fx/amass_empty" -- train --data "$fx/amass_empty" --out "$c/run" "${tr_args[@]}"
nc train_not_npz;        X=1 t 1 -o "$c/run" -m "$fx/amass_junk/clip.npz" -- train --data "$fx/amass_junk" --out "$c/run" "${tr_args[@]}"
nc train_nan_poses;      t 1 -o "$c/run" -m "$fx/amass_nan/clip.npz" -m poses -- train --data "$fx/amass_nan" --out "$c/run" "${tr_args[@]}"
nc train_bad_config;     X=1 t 1 -o "$c/run" -m "$fx/bad_config.json" -- train --data "$fx/res.npz" --config "$fx/bad_config.json" --out "$c/run" "${tr_args[@]}"
nc train_unwritable_out; t 1 -m "$unwritable/run" -- train --data "$fx/res.npz" --out "$unwritable/run" "${tr_args[@]}"

# --- body info / pose, render: body models and pose files ------------------------------------------------------
nc body_info_valid; good body_info_valid body info "$fx/body.npz"
bi() {  # bi CASE MODEL [FIELD]
  nc "body_info_$1"
  local -a m=(-m "$fx/$2")
  [ -z "${3:-}" ] || m+=(-m "$3")
  t 1 "${m[@]}" -- body info "$fx/$2"
}
X=1 bi missing_file none.npz
X=1 bi empty_file empty.npz
X=1 bi truncated body_truncated.npz
bi wrong_format res.npz v_template
bi nan_v_template body_nan.npz v_template
X=1 bi joint_count body_50_joints.npz weights
bi faces_out_of_range body_faces_out_of_range.npz faces
X=1 bi no_faces body_no_faces.npz "'f'"
X=1 bi parent_after_child body_parent_after_child.npz parents
nc body_pose_valid; X=1 good body_pose_valid body pose --poses "$fx/res.npz" --frame 2 --obj "$c/x.obj"
bp() {  # bp CASE POSES FRAME [FIELD]
  nc "body_pose_$1"
  local -a m=(-m "$fx/$2")
  [ -z "${4:-}" ] || m+=(-m "$4")
  t 1 -o "$c/x.obj" "${m[@]}" -- body pose --poses "$fx/$2" --frame "$3" --obj "$c/x.obj"
}
X=1 bp missing_file none.npz 0
X=1 bp nan_poses res_nan_poses.npz 1 poses
bp frame_out_of_range res.npz 3 frame
X=1 bp negative_frame res.npz -1 frame
X=1 bp zero_frames res_zero_frames.npz 0 frame
nc body_pose_unwritable_out; X=1 t 1 -m "$unwritable/x.obj" -- body pose --poses "$fx/res.npz" --obj "$unwritable/x.obj"
nc render_valid; X=1 good render_valid render body --poses "$fx/res.npz" --frames 0 --width 64 --height 64 --out "$c/x.png"
r() {  # r CASE POSES FRAMES [FIELD]
  nc "render_$1"
  local -a m=(-m "$fx/$2")
  [ -z "${4:-}" ] || m+=(-m "$4")
  t 1 -o "$c/x.png" "${m[@]}" -- render body --poses "$fx/$2" --frames "$3" --width 64 --height 64 --out "$c/x.png"
}
X=1 r missing_file none.npz 0
X=1 r nan_poses res_nan_poses.npz 0,1 poses
X=1 r frame_out_of_range res.npz 0,7 frame
X=1 r wrong_format k3.npz 0 poses
nc render_model_truncated; t 1 -o "$c/x.png" -m "$fx/body_truncated.npz" -- render body --model "$fx/body_truncated.npz" --width 64 --height 64 --out "$c/x.png"
nc render_unwritable_out; t 1 -m "$unwritable/x.png" -- render body --width 64 --height 64 --out "$unwritable/x.png"

wait
if [ "$jobs_max" -gt 1 ]; then cat "$res"/*.txt 2>/dev/null; fi
cat "$res"/*.tsv >>"${BAD_INPUTS_TSV:-/dev/null}" 2>/dev/null
n_ok=$(cat "$res"/*.txt 2>/dev/null | grep -c '^ok:')
n_fail=$(cat "$res"/*.txt 2>/dev/null | grep -c '^FAIL:')
n_skip=$(cat "$res"/*.txt 2>/dev/null | grep -c '^SKIP:')
[ -z "${BAD_INPUTS_LIST:-}" ] || exit 0
more=""
[ "$n_more" = 0 ] || more=" ($n_more more with BAD_INPUTS_FULL=1)"
echo "bad inputs: $n_ok ok, $n_fail failed, $n_skip skipped in $(($(date +%s) - start)) s$more"
[ "$n_fail" = 0 ]
