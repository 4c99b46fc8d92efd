// 2D keypoint files -> MultiViewKeypoints2D (skelformer/keypoints/keypoints2d.h), one source per camera.
//
// Sources (each is one camera unless stated):
//   folder of *.json   OpenPose: one file per frame (frame number = the last number in the file name), with
//                      `people[]` holding `pose_keypoints_2d` (K x 3), optionally `hand_left_keypoints_2d`,
//                      `hand_right_keypoints_2d` (21 x 3 each, OpenPose hand order = hand21), `face_keypoints_2d`
//                      (ignored) and `person_id` (int or [int]; -1 = none). Pose2Sim writes the same.
//   folder of folders  a folder whose sub-folders are such camera folders (Pose2Sim's pose/), in name order.
//   file.json          MMPose / RTMPose predictions ([{"frame_id", "instances": [{"keypoints": [[x, y]...],
//                      "keypoint_scores": [...], "track_id"?}]}], or {"instance_info": [...]}), COCO-WholeBody
//                      / COCO result lists ([{"image_id", "keypoints": [x, y, s, ...], "track_id"?}], frames in
//                      image_id order), or MediaPipe-style JSON ([{"frame"?, "landmarks": [[{"x", "y",
//                      "visibility"|"score"}...] per person] or [{"x", ...}...]}]).
//   file.csv           MediaPipe-style CSV: a header row, one row per frame and person; optional `frame` and
//                      `person` columns, then per keypoint `<name>_x`, `<name>_y`, `<name>_visibility` (or
//                      `_score`) with the layout's names, or `x<i>`, `y<i>`, `visibility<i>`/`score<i>`.
//   file.npz           the project's 2D npz: `keypoints2d` [C, F, P, K, 3], `camera_names` [C], `layout`,
//                      optional `fps`, `person_ids` [C, F, P] (all cameras in one source).
// Pixel conventions: OpenPose, MMPose and COCO coordinates put the centre of pixel (0, 0) at (0, 0); 0.5 is added
// to reach the project's corner convention (skelformer/camera/camera.h). MediaPipe coordinates in [0, 1] are
// normalised and multiplied by the image size (required then); npz files are already in the project convention.
// Scores are clamped to [0, 1]; a keypoint with score 0, null or non-finite coordinates is missing.
// Frames are aligned by index (OpenPose: by the number in the file name). Cameras with fewer frames are padded
// with empty frames and reported with log_warn, unless `strict_frames` makes that an error. A malformed or
// truncated file is an error naming the file, unless `skip_bad_files` turns it into an empty frame (warned).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "skelformer/keypoints/keypoints2d.h"

namespace skelformer {

struct Keypoints2DReadOptions {
  std::string layout;           // layout of the keypoints in the files (body25b, coco17, blazepose33, ...)
  std::string output_layout;    // convert to this layout by name ("" = keep `layout`)
  bool openpose_hands = true;   // use OpenPose hand arrays when the output layout has hand keypoints
  int image_width = 0, image_height = 0;  // for normalised (MediaPipe) coordinates
  double fps = 0.0;             // recorded in the result (0 = unknown)
  bool strict_frames = false;   // cameras with different frame counts: error instead of padding
  bool skip_bad_files = false;  // malformed frame files: empty frame + warning instead of an error
};

/// One entry per camera (or one folder of camera folders, or one npz holding every camera).
MultiViewKeypoints2D read_keypoints2d(const std::vector<std::string>& sources, const Keypoints2DReadOptions& options);

/// The sources of read_keypoints2d as blocks of frames (keypoints/keypoints2d.h Keypoints2DBlocks), with the same
/// options, values and errors. The project's 2D npz is streamed from its file: one NpzArrayStream per camera for
/// `keypoints2d` and for `person_ids`, converted (and re-laid out) a block at a time, so memory does not grow with
/// the capture's length; its CRC is checked by finish(). Every other source (and an npz in Fortran order) is read
/// whole by read_keypoints2d and handed out from memory.
std::unique_ptr<Keypoints2DBlocks> open_keypoints2d(const std::vector<std::string>& sources,
                                                    const Keypoints2DReadOptions& options);

/// The project's 2D npz (see above), written atomically.
void write_keypoints2d_npz(const std::string& path, const MultiViewKeypoints2D& kp);

}  // namespace skelformer
