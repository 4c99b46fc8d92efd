// The whole capture (`skelformer capture`): videos or 2D keypoints from calibrated cameras -> 3D keypoints ->
// SMPL+H motion -> animation files, every stage's output in one folder.
//
// Stages and what each writes into `out_dir` (each file atomically: a temporary name renamed when complete):
//   detect       keypoints2d.npz (the project's 2D npz), and with videos openpose/<camera>_json/ (OpenPose JSON
//                per frame). With 2D keypoint files as input this stage reads them (any layout the readers
//                know) and writes them as keypoints2d.npz.
//   triangulate  keypoints3d.npz (the DLT's 3D keypoints in the 2D layout, with their diagnostics, unfiltered)
//                and keypoints3d.trc (OpenSim markers with Pose2Sim's names, Pose2Sim's axes when up is +z,
//                filtered as the solve stage sees them).
//   solve        motion.npz: the IK results npz (AMASS-compatible, solve's members) plus `valid` [F] uint8
//                (1 = solved from data, 0 = filled or held) and `frame_issue` [F] uint8 (FrameIssue codes).
//                The 3D keypoints are low-pass filtered first (temporal_filter.h); frames without a person,
//                with too few keypoints or with a poor fit are filled or held (gap_fill.h).
//   export       motion.bvh (io/motion_bvh.h) and motion.glb (io/motion_gltf.h: the skinned, animated mesh) in
//                the export frame (io/export_frame.h) built from the scene: +Y up, the floor at y = 0
//                (export_capture_motion). motion.npz stays in the world frame.
//   overlay      with overlay.every > 0 and videos: overlay/<camera>_<frame>.png, the fitted mesh over every
//                every-th video frame of each camera (capture_overlay.h), and <camera>.mp4 with overlay.video.
// Then summary.json (CaptureSummary). `from` reruns from a stage with what `out_dir` holds; a stage that runs
// first removes its own and the later stages' outputs and summary.json, so the folder never mixes two runs.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/ik/solver.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/pipeline/capture_overlay.h"
#include "skelformer/pipeline/capture_scene.h"
#include "skelformer/pipeline/capture_summary.h"
#include "skelformer/pipeline/gap_fill.h"
#include "skelformer/pipeline/temporal_filter.h"
#include "skelformer/triangulation/dlt.h"
#include "skelformer/triangulation/person_selection.h"

namespace skelformer {

enum class CaptureStage { kDetect = 0, kTriangulate = 1, kSolve = 2, kExport = 3 };

/// "detect" | "triangulate" | "solve" | "export".
CaptureStage parse_capture_stage(const std::string& s);
std::string capture_stage_name(CaptureStage s);

struct CaptureOptions {
  std::string calibration;                // calibration file (io/calibration_io.h)
  std::string calibration_units = "auto";
  std::vector<std::string> videos;        // one per camera, or
  std::vector<std::string> keypoints2d;   // 2D keypoint sources (io/keypoints2d_io.h) with
  std::string layout;                     // their layout
  std::string out_dir;
  CaptureStage from = CaptureStage::kDetect;
  double fps = 0;                         // 0: the videos' (or the 2D files'); unknown -> 30 with a warning

  DetectorOptions detector;               // models_dir must be resolved
  int64_t max_frames = 0;                 // detect: at most this many frames (0 = all)
  bool openpose_json = true;              // detect: also OpenPose JSON per frame

  TriangulationOptions triangulation;
  PersonSelectionOptions person_selection;  // one person is captured

  bool filter = true;
  TemporalFilterOptions keypoint_filter;  // on the 3D keypoints before solve
  double pose_filter_cutoff_hz = 0;       // > 0: also on the solved rotations (quaternions) and translation

  std::string weights_path;               // resolved (ik/weights.h resolve_weights_path)
  std::string body = "default";
  SolveOptions solve;
  int min_body_keypoints = 6;             // of the 12 torso and limb points (COCO's 17 without the face)
  bool require_legs = true;               // and a knee or ankle of each leg, for a frame to be solved
  double max_fit_error_m = 0.10;          // solve's keypoint_error above this: the frame is a poor fit
  GapPolicy gaps;

  std::string up = "auto";                // auto | +-x | +-y | +-z
  bool estimate_floor = true;
  double bvh_units_per_metre = 100.0;

  CaptureOverlayOptions overlay;          // every > 0: draw the body on the videos (needs `videos`)
};

/// The file names inside out_dir.
struct CapturePaths {
  std::string dir, keypoints2d, openpose_dir, keypoints3d, trc, motion, bvh, glb, overlay_dir, summary;
  explicit CapturePaths(const std::string& out_dir);
};

/// Runs the stages from `options.from` on; prints nothing itself (logs and Progress on stderr). Throws Error
/// naming the missing file when `from` needs an output of an earlier stage that `out_dir` lacks.
CaptureSummary run_capture(const CaptureOptions& options);

/// Per frame: kNoPerson (no keypoint triangulated), kFewKeypoints (fewer than `min_body_keypoints` of the 12
/// torso and limb points of COCO's 17 -- shoulders, elbows, wrists, hips, knees, ankles -- or, with
/// `require_legs`, a leg without its knee and its ankle: the solve would invent it) or kNone. The layout must be
/// registered.
std::vector<FrameIssue> keypoint_frame_issues(const Keypoints3D& k, int min_body_keypoints, bool require_legs = true);

/// Per frame of motion.npz at `path` (`frames` frames): its `frame_issue` codes, or from `valid` alone (0 ->
/// kPoorFit) in a file written before the codes existed, or kNone everywhere when it has neither. Throws Error
/// naming the file for a wrong length or an unknown code.
std::vector<FrameIssue> read_frame_issues(const std::string& path, int64_t frames);

/// The export frame (io/export_frame.h) of the scene: the shortest-arc rotation taking `up` to +Y and, when the
/// floor was estimated, the shift that puts it at y = 0.
ExportFrame capture_export_frame(const CaptureScene& scene);

/// The export step: `motion` on `body`, moved into the scene's export frame, as BVH at `bvh_path` and, when
/// `glb_path` is not empty, as a skinned, animated glb there.
void export_capture_motion(const MotionSequence& motion, const BodyModel& body, const CaptureScene& scene,
                           const std::string& bvh_path, double units_per_metre, const std::string& glb_path = "");

}  // namespace skelformer
