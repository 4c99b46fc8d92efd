// Writer for detected 2D keypoints as OpenPose-style JSON (one file per frame, one folder per camera). The
// project's 2D-keypoint npz is written by write_keypoints2d_npz (io/keypoints2d_io.h).
//
// OpenPose JSON, as Pose2Sim and OpenPose write it: <out>/<camera>_json/<camera>_<frame:012d>_keypoints.json
// holding {"version": 1.3, "people": [{"person_id": [id], "pose_keypoints_2d": [x, y, c] * K,
// "hand_left_keypoints_2d": [x, y, c] * 21, "hand_right_keypoints_2d": ..., "face_keypoints_2d": [], ...}]}.
// pose_keypoints_2d is in the data's layout order (e.g. wholebody65); the hand arrays are filled when the layout
// has the 21 hand points of that side (COCO-WholeBody order), else left empty. Coordinates are written in
// OpenPose's convention (pixel centre of (0, 0) at 0: project x - 0.5); missing keypoints are 0, 0, 0.
// Frames where a view has no person get "people": [].
//
#pragma once

#include <string>

#include "skelformer/keypoints/keypoints2d.h"

namespace skelformer {

/// Writes every camera's folder under `out_dir` (created if needed). Each folder is written as
/// <camera>_json.partial and renamed to <camera>_json when all its frames are written (replacing the folder of an
/// earlier run), so an interrupted run never leaves a <camera>_json that lacks frames.
/// Returns the number of files written.
int64_t write_openpose_json_folders(const MultiViewKeypoints2D& kp, const std::string& out_dir);

}  // namespace skelformer
