#!/usr/bin/python3
"""Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/ (docs/fuzzing.md).

Seeds are small valid inputs of each format: cut from the real files in ../shared/data (the Pose2Sim demo's
calibration, OpenPose JSON and TRC, a CMU BVH, an AIST++ clip) and, for formats that data lacks, written here
in the layout each reader documents. fuzz/corpus/SOURCE.md names the origin and licence of each.
Usage: fuzz/make_seeds.py [SHARED_DATA] [IK_WEIGHTS]
  IK_WEIGHTS: a small weights file (e.g. from `skelformer train --config <tiny json> --iterations 2`), copied as
  the ik_weights seed when given.
"""
import io
import json
import os
import shutil
import sys
import tomllib
import zipfile

import numpy as np

ROOT = os.path.dirname(os.path.abspath(__file__))
SHARED = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "..", "shared", "data")
P2S = os.path.join(SHARED, "pose2sim-demo")
CORPUS = os.path.join(ROOT, "corpus")


def put(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(d, name), mode) as f:
        f.write(data)


def npz_bytes(arrays, compress=True):
    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    return buf.getvalue()


def npy_bytes(a):
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


# --- npy / npz -------------------------------------------------------------------------------------------
aist = np.load(os.path.join(SHARED, "aist-smpl", "gBR_sBM_cAll_d04_mBR0_ch01.npz"))
put("npy", "float32_2d.npy", npy_bytes(aist["trans"][:3]))
put("npy", "float64_scalar.npy", npy_bytes(np.array(60.0)))
put("npy", "int64_fortran.npy", npy_bytes(np.asfortranarray(np.arange(12, dtype=np.int64).reshape(3, 4))))
put("npy", "uint32_be.npy", npy_bytes(np.arange(6, dtype=">u4")))
put("npy", "unicode.npy", npy_bytes(np.array(["neutral", "cam_01"])))
put("npy", "bytes.npy", npy_bytes(np.array([b"ab", b"c"])))
put("npy", "bool.npy", npy_bytes(np.array([True, False])))
put("npz", "mixed_deflated.npz", npz_bytes({"a": np.eye(3, dtype=np.float32), "s": np.array("x"), "i": np.arange(4)}))
put("npz", "mixed_stored.npz", npz_bytes({"a": np.eye(2), "b": np.zeros((0, 3))}, compress=False))

# --- AMASS-layout motion (AIST++ clip, 3 frames) -----------------------------------------------------------
clip = {k: (aist[k][:3] if aist[k].ndim else aist[k]) for k in aist.files}
put("amass_npz", "aist_split_layout.npz", npz_bytes(clip))
poses = np.concatenate([clip["root_orient"], clip["pose_body"], np.zeros((3, 90), np.float32)], axis=1)
put("amass_npz", "amass_poses156.npz", npz_bytes({"poses": poses.astype(np.float64), "trans": clip["trans"],
                                                  "betas": np.zeros(16), "gender": np.array("male"),
                                                  "mocap_framerate": np.array(60.0)}))
put("amass_npz", "smpl_poses72.npz", npz_bytes({"poses": poses[:, :72], "trans": clip["trans"]}))

# --- body model (a tiny SMPL-family model: 8 vertices, 24 joints) ------------------------------------------
rng = np.random.default_rng(0)
V, J, S = 8, 24, 2
parents = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21])
w = rng.random((V, J)).astype(np.float32)
body = {"v_template": rng.random((V, 3)).astype(np.float32), "weights": w / w.sum(1, keepdims=True),
        "shapedirs": (0.01 * rng.standard_normal((V, 3, S))).astype(np.float32),
        "posedirs": np.zeros((V, 3, 9 * (J - 1)), np.float32),
        "J_regressor": np.full((J, V), 1.0 / V, np.float32),
        "kintree_table": np.stack([np.where(parents < 0, 4294967295, parents), np.arange(J)]).astype(np.int64),
        "f": np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [5, 6, 7]], np.uint32), "gender": np.array("neutral"),
        "kpreg_coco17": np.full((17, V), 1.0 / V, np.float32),
        "kpnames_coco17": np.array([f"k{i}" for i in range(17)])}
put("body_model_npz", "tiny_smpl.npz", npz_bytes(body))

# --- calibration ---------------------------------------------------------------------------------------------
toml_path = os.path.join(P2S, "S00_Calibration", "Calib_qualisys.toml")
toml_text = open(toml_path).read()
put("calibration_toml", "pose2sim_qualisys.toml", toml_text)
cams = [c for k, c in tomllib.loads(toml_text).items() if isinstance(c, dict) and "matrix" in c]
put("calibration_toml", "one_camera_fisheye.toml", "[metadata]\nadjusted = false\n\n[cam_a]\nname = \"a\"\n"
    "size = [640.0, 480.0]\nmatrix = [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]\n"
    "distortions = [0.1, 0.01, 0.0, 0.0]\nrotation = [0.0, 0.0, 0.0]\ntranslation = [0.0, 0.0, 3.0]\n"
    "fisheye = true\n")
put("calibration_json", "cameras_list.json", json.dumps({"cameras": cams[:2], "units": "m"}, indent=1))
put("calibration_json", "cameras_by_name.json", json.dumps({c["name"]: {k: v for k, v in c.items() if k != "name"}
                                                            for c in cams[2:]}))


def cv_mat(name, rows, cols, values):
    vals = ", ".join(repr(float(v)) for v in values)
    return f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {vals} ]\n"


c0 = cams[0]
K = np.array(c0["matrix"]).ravel()
one = "%YAML:1.0\n---\nimage_width: 1088\nimage_height: 1920\n" + cv_mat("camera_matrix", 3, 3, K) + \
    cv_mat("distortion_coefficients", 1, 4, c0["distortions"]) + cv_mat("rvec", 3, 1, c0["rotation"]) + \
    cv_mat("tvec", 3, 1, c0["translation"])
put("calibration_opencv", "one_camera.yml", one)
xml = ("<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>1088</image_width>\n"
       "<image_height>1920</image_height>\n<camera_matrix type_id=\"opencv-matrix\">\n  <rows>3</rows>\n"
       "  <cols>3</cols>\n  <dt>d</dt>\n  <data>\n    " + " ".join(repr(float(v)) for v in K) +
       "</data></camera_matrix>\n<distortion_coefficients type_id=\"opencv-matrix\">\n  <rows>1</rows>\n"
       "  <cols>4</cols>\n  <dt>d</dt>\n  <data>\n    " + " ".join(repr(float(v)) for v in c0["distortions"]) +
       "</data></distortion_coefficients>\n</opencv_storage>\n")
put("calibration_opencv", "one_camera.xml", xml)
names = [c["name"] for c in cams]
intri = "%YAML:1.0\n---\nnames:\n" + "".join(f"  - \"{n}\"\n" for n in names)
extri = "%YAML:1.0\n---\nnames:\n" + "".join(f"  - \"{n}\"\n" for n in names)
for c in cams:
    n = c["name"]
    intri += cv_mat(f"K_{n}", 3, 3, np.array(c["matrix"]).ravel()) + \
        cv_mat(f"dist_{n}", 1, 5, list(c["distortions"]) + [0.0]) + f"H_{n}: {int(c['size'][1])}\nW_{n}: {int(c['size'][0])}\n"
    extri += cv_mat(f"R_{n}", 3, 1, c["rotation"]) + cv_mat(f"T_{n}", 3, 1, c["translation"])
put("calibration_opencv", "easymocap_in_one.yml", intri + extri.split("---\n", 1)[1].split("\n", len(names) + 1)[-1])
put("calibration_easymocap", "pose2sim_as_easymocap.yml", intri + "\n#extri\n" + extri)

# --- 2D keypoints ----------------------------------------------------------------------------------------------
pose_dir = os.path.join(P2S, "S00_P00_SingleParticipant", "S00_P00_T00_StaticTrial", "pose", "cam01_json")
frames = [open(os.path.join(pose_dir, f)).read() for f in sorted(os.listdir(pose_dir))[:3]]
put("keypoints2d_openpose", "pose2sim_static_3frames.json", "\n#frame\n".join(frames))
put("keypoints2d_openpose", "empty_people.json", "#sf layout=body25\n" + json.dumps({"version": 1.3, "people": []}))
people = json.loads(frames[0])["people"]
flat = people[0]["pose_keypoints_2d"][:17 * 3]
xy = [[flat[3 * i], flat[3 * i + 1]] for i in range(17)]
sc = [flat[3 * i + 2] for i in range(17)]
put("keypoints2d_json", "mmpose.json", json.dumps([{"frame_id": 0, "instances": [{"keypoints": xy, "keypoint_scores": sc,
                                                                                   "track_id": 1}]},
                                                   {"frame_id": 1, "instances": []}]))
put("keypoints2d_json", "mmpose_instance_info.json", json.dumps({"instance_info": [{"frame_id": 0, "instances": [
    {"keypoints": xy, "keypoint_scores": sc}]}]}))
put("keypoints2d_json", "coco_results.json", json.dumps([{"image_id": 3, "keypoints": flat, "score": 0.9},
                                                         {"image_id": 4, "keypoints": flat, "track_id": 2}]))
lm = [{"x": (i % 10) / 10.0, "y": (i // 10) / 4.0, "visibility": 0.9} for i in range(33)]
put("keypoints2d_json", "mediapipe.json", "#sf layout=blazepose33 width=1920 height=1080\n" +
    json.dumps([{"frame": 0, "landmarks": [lm]}, {"frame": 1, "landmarks": lm}]))
head = ",".join(["frame", "person"] + [f"{a}{i}" for i in range(33) for a in ("x", "y", "visibility")])
rows = [",".join([str(f), "0"] + [f"{v:.4f}" for p in lm for v in (p["x"], p["y"], p["visibility"])]) for f in range(2)]
put("keypoints2d_csv", "mediapipe_indexed.csv", "#sf layout=blazepose33 width=640 height=480\n" + head + "\n" +
    "\n".join(rows) + "\n")
coco_names = ["nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
              "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
              "right_knee", "left_ankle", "right_ankle"]
head = ",".join(["frame"] + [f"{n}_{a}" for n in coco_names for a in ("x", "y", "score")])
put("keypoints2d_csv", "named_coco17.csv", head + "\n" + "0," + ",".join(f"{v:.3f}" for v in flat) + "\n")
kp2 = np.zeros((2, 2, 1, 17, 3), np.float32)
kp2[..., :2] = np.array(xy, np.float32)
kp2[..., 2] = np.array(sc, np.float32)
put("keypoints2d_npz", "two_cameras.npz", npz_bytes({"keypoints2d": kp2, "camera_names": np.array(["cam_01", "cam_02"]),
                                                     "layout": np.array("coco17"), "fps": np.array(60.0),
                                                     "person_ids": np.zeros((2, 2, 1), np.int64)}))

# --- 3D keypoints and TRC ----------------------------------------------------------------------------------------
kp3 = (rng.random((2, 17, 3)) * 1.5).astype(np.float32)
put("keypoints3d_npz", "coco17.npz", npz_bytes({"keypoints": kp3, "confidence": np.ones((2, 17), np.float32),
                                                "layout": np.array("coco17"), "fps": np.array(30.0),
                                                "reprojection_error": np.full((2, 17), 2.5, np.float32),
                                                "views_used": np.full((2, 17), 3, np.int32),
                                                "camera_names": np.array(["a", "b", "c"])}))
trc_path = os.path.join(P2S, "S00_P01_MultiParticipants", "S00_P01_T00_StaticTrialParticipant1", "pose-3d",
                        "S00_P01_T00_StaticTrialParticipant1_0-12.trc")
trc = open(trc_path).read().splitlines(keepends=True)
header_end = next(i for i, l in enumerate(trc) if l.strip() and l.split("\t")[0] == "1") if any(
    l.split("\t")[0] == "1" for l in trc) else 6
put("trc", "pose2sim_static_2frames.trc", "".join(trc[:header_end + 2]).replace("\t12\t21\t", "\t2\t21\t", 1))

# --- BVH (CMU 01_01: hierarchy and 3 frames) ---------------------------------------------------------------------
bvh = open(os.path.join(SHARED, "cmu-bvh", "01_01.bvh")).read().splitlines(keepends=True)
m = next(i for i, l in enumerate(bvh) if l.startswith("MOTION"))
body_lines = bvh[:m + 1] + ["Frames: 3\n", bvh[m + 2]] + bvh[m + 3:m + 6]
put("bvh", "cmu_01_01_3frames.bvh", "".join(body_lines))
put("bvh", "two_joints.bvh", "HIERARCHY\nROOT hip\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
    "Zrotation Xrotation Yrotation\n  JOINT knee\n  {\n    OFFSET 0 -40 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n"
    "0 90 0 0 0 0 10 20 30\n1 90 0 5 0 0 15 20 30\n")

# --- TF.js graph model (two layers, one float16-quantised and one uint8-quantised weight) -----------------------
def dims(shape):
    return {"dim": [{"size": str(s)} for s in shape]}


nodes = [
    {"name": "input", "op": "Placeholder", "attr": {"dtype": {"type": "DT_FLOAT"}, "shape": {"shape": dims([1, 2])}}},
    {"name": "w", "op": "Const", "attr": {"value": {"tensor": {"dtype": "DT_FLOAT", "tensorShape": dims([2, 2])}},
                                          "dtype": {"type": "DT_FLOAT"}}},
    {"name": "b", "op": "Const", "attr": {"value": {"tensor": {"dtype": "DT_FLOAT", "tensorShape": dims([2])}},
                                          "dtype": {"type": "DT_FLOAT"}}},
    {"name": "mm", "op": "_FusedMatMul", "input": ["input", "w", "b"],
     "attr": {"T": {"type": "DT_FLOAT"}, "fused_ops": {"list": {"s": ["Qmlhc0FkZA=="]}}, "num_args": {"i": "1"},
              "transpose_a": {"b": False}, "transpose_b": {"b": False}}},
    {"name": "out", "op": "Sigmoid", "input": ["mm"], "attr": {"T": {"type": "DT_FLOAT"}}},
]
weights = [{"name": "w", "shape": [2, 2], "dtype": "float32", "quantization": {"dtype": "float16",
                                                                               "original_dtype": "float32"}},
           {"name": "b", "shape": [2], "dtype": "float32", "quantization": {"dtype": "uint8", "min": -1.0,
                                                                            "scale": 0.01,
                                                                            "original_dtype": "float32"}}]
model = {"format": "graph-model", "modelTopology": {"node": nodes},
         "signature": {"outputs": {"out:0": {"name": "out:0", "dtype": "DT_FLOAT"}}},
         "weightsManifest": [{"paths": ["group1-shard1of1.bin"], "weights": weights}]}
shard = np.array([1.0, 0.5, -0.5, 2.0], np.float16).tobytes() + bytes([100, 150])
put("tfjs_model", "two_layers.bin", json.dumps(model).encode() + b"\n#shard group1-shard1of1.bin\n" + shard)

# --- IK weights ---------------------------------------------------------------------------------------------------
if len(sys.argv) > 2:
    d = os.path.join(CORPUS, "ik_weights")
    os.makedirs(d, exist_ok=True)
    shutil.copyfile(sys.argv[2], os.path.join(d, "tiny_config.npz"))

for t in sorted(os.listdir(CORPUS)):
    p = os.path.join(CORPUS, t)
    if os.path.isdir(p):
        files = os.listdir(p)
        print(f"{t}: {len(files)} seeds, {sum(os.path.getsize(os.path.join(p, f)) for f in files)} bytes")
