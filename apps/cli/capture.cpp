// skelformer capture: videos or 2D keypoints + calibration -> 3D keypoints -> SMPL+H motion -> BVH and glb, in one
// folder; with --overlay the fitted body drawn on the videos.
#include <cstdio>

#include "command.h"
#include "fit_flags.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/ik/weights.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/pipeline/capture.h"

namespace skelformer::cli {
namespace {

int run_capture_command(const std::vector<std::string>& args) {
  CLI::App app{"The whole capture: videos (or 2D keypoints) from calibrated cameras -> detect -> triangulate -> "
               "filter -> solve -> export.\nWrites into --out: keypoints2d.npz, openpose/ (with --videos), "
               "keypoints3d.npz, keypoints3d.trc, motion.npz, motion.bvh, motion.glb, summary.json and with --overlay "
               "overlay/ (docs/capture.md).",
               "skelformer capture"};
  CaptureOptions o;
  std::string from = "detect", model = DetectorOptions{}.pose_model, hand_model = DetectorOptions{}.hand_model,
              models, selection = "combinations";
  bool no_hands = false, no_json = false, no_filter = false, no_mirror = false;
  app.add_option("--calib", o.calibration, "Calibration: Pose2Sim/anipose/FreeMoCap .toml, EasyMocap intri.yml/extri.yml "
                                           "(or their folder), OpenCV .yml/.xml, or .json")->required();
  auto* videos = app.add_option("--videos", o.videos, "one video (or image folder) per camera, frame-aligned")
                     ->expected(1, -1);
  auto* kp2d = app.add_option("--keypoints2d", o.keypoints2d, "instead of videos: one folder of OpenPose JSON per camera, "
                              "a folder of such folders, MMPose/COCO/MediaPipe .json or .csv per camera, or one 2D .npz")
                   ->expected(1, -1);
  videos->excludes(kp2d);
  app.add_option("--layout", o.layout, "Keypoint layout of the --keypoints2d files: " + [] {
    std::string s;
    for (const auto& n : layout_names()) s += (s.empty() ? "" : ", ") + n;
    return s;
  }());
  app.add_option("--out", o.out_dir, "output folder")->required();
  app.add_option("--from", from, "rerun from this stage with what --out holds")
      ->check(CLI::IsMember({"detect", "triangulate", "solve", "export"}))->capture_default_str();
  app.add_option("--fps", o.fps, "frame rate (0 = the videos'; 2D files carry none: then 30 unless given)")
      ->capture_default_str();
  // detect (same names as `skelformer detect`)
  app.add_option("--model", model, "pose landmark model")->check(CLI::IsMember({"lite", "full", "heavy"}))
      ->capture_default_str();
  app.add_flag("--no-hands", no_hands, "skip the hand landmark model");
  app.add_option("--hand-model", hand_model, "hand landmark model")->check(CLI::IsMember({"full", "lite"}))
      ->capture_default_str();
  app.add_option("--models", models, "detector model directory (default: $SKELFORMER_MODELS, else <source>/models)");
  app.add_option("--frames", o.max_frames, "process at most this many frames (0 = all)")->check(CLI::NonNegativeNumber);
  app.add_flag("--no-json", no_json, "with --videos: no OpenPose JSON beside keypoints2d.npz");
  // triangulate (same names as `skelformer triangulate`)
  app.add_option("--threshold", o.triangulation.score_threshold, "2D scores below this are occluded")->capture_default_str();
  app.add_option("--max-reproj", o.triangulation.max_reprojection_px, "drop views while the mean reprojection error "
                 "(px) is above this")->capture_default_str();
  app.add_option("--min-views", o.triangulation.min_views, "fewest views for a 3D point")->capture_default_str();
  app.add_flag("--undistort", o.triangulation.undistort, "undistort the 2D keypoints first");
  app.add_option("--selection", selection, "view selection: combinations (Pose2Sim), greedy, ransac, none")
      ->capture_default_str();
  app.add_option("--calib-units", o.calibration_units, "translation units in the calibration: auto, m, mm")
      ->capture_default_str();
  // filter
  app.add_flag("--no-filter", no_filter, "no temporal filtering of the 3D keypoints (nor of the poses)");
  app.add_option("--filter-cutoff", o.keypoint_filter.cutoff_hz, "low-pass cutoff (Hz) of the zero-phase Butterworth "
                 "filter on the 3D keypoints")->capture_default_str();
  app.add_option("--pose-filter-cutoff", o.pose_filter_cutoff_hz, "also filter the solved rotations (as quaternions) "
                 "and translation at this cutoff (Hz; 0 = off)")->capture_default_str();
  // solve (same names as `skelformer solve`)
  app.add_option("--weights", o.weights_path, "IK weights (default: $SKELFORMER_WEIGHTS, else the shipped weights)");
  app.add_option("--body", o.body, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  app.add_flag("--no-mirror", no_mirror, "turn solve's mirror test off (faster, less accurate)");
  FitFlags fit;
  fit.add_to(&app);
  bool legs_optional = false;
  app.add_option("--min-keypoints", o.min_body_keypoints, "a frame is solved when at least this many of the 12 torso and "
                 "limb keypoints (shoulders, elbows, wrists, hips, knees, ankles) are triangulated")->capture_default_str();
  app.add_flag("--legs-optional", legs_optional, "solve frames without a knee or ankle of each leg too (else they are "
               "filled or held: the solve would invent the leg)");
  app.add_option("--max-fit-error", o.max_fit_error_m, "a solved frame whose mean keypoint distance (m) is above this "
                 "is a poor fit, filled or held")->capture_default_str();
  app.add_option("--max-gap", o.gaps.max_fill_seconds, "gaps up to this long (s) are interpolated; longer ones hold "
                 "the last good pose")->capture_default_str();
  // scene and export
  app.add_option("--up", o.up, "world up direction: auto (cameras and body), +x, -x, +y, -y, +z, -z")
      ->check(CLI::IsMember({"auto", "+x", "-x", "+y", "-y", "+z", "-z"}))->capture_default_str();
  app.add_flag("--floor,!--no-floor", o.estimate_floor, "estimate the floor height from the feet (default on)");
  // overlay
  app.add_option("--overlay", o.overlay.every, "draw the fitted body on every N-th frame of each video: "
                 "overlay/<camera>_<frame>.png (needs --videos; 0 = off)")->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--overlay-video", o.overlay.video, "with --overlay: also overlay/<camera>.mp4 of those frames");
  app.add_option("--overlay-alpha", o.overlay.alpha, "the overlaid body's opacity")->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  o.from = parse_capture_stage(from);
  if (o.from == CaptureStage::kDetect) {
    SF_THROW_IF(o.videos.empty() && o.keypoints2d.empty(), "capture: give --videos or --keypoints2d (or --from a later "
                "stage with a folder that holds its inputs)");
  }
  if (!o.keypoints2d.empty()) {
    SF_THROW_IF(o.layout.empty(), "capture --keypoints2d: --layout is required (e.g. body25b, coco17)");
    get_layout(o.layout);  // an unknown layout fails here, listing the known ones
  }
  SF_THROW_IF(o.overlay.every > 0 && o.videos.empty(), "capture --overlay draws the body on the camera videos: it "
              "needs --videos (2D keypoint files carry no images){}", o.from > CaptureStage::kDetect
              ? "; with --from a later stage, give the videos of the capture again" : "");
  SF_THROW_IF(o.overlay.video && o.overlay.every == 0, "capture --overlay-video: give --overlay N too");
  o.triangulation.selection = parse_view_selection(selection);
  o.filter = !no_filter;
  o.require_legs = !legs_optional;
  o.solve.mirror_test = !no_mirror;
  fit.apply(o.solve);
  o.openpose_json = !no_json;
  if (!o.videos.empty() && o.from == CaptureStage::kDetect) {
    o.detector.models_dir = resolve_models_dir(models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
    o.detector.pose_model = model;
    o.detector.hands = !no_hands;
    o.detector.hand_model = hand_model;
  }
  if (o.from <= CaptureStage::kSolve) o.weights_path = resolve_weights_path(o.weights_path, SKELFORMER_SOURCE_DIR);

  const CaptureSummary s = run_capture(o);
  std::printf("%s", format_capture_summary(s).c_str());
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("capture", "videos or 2D keypoints + calibration -> 3D keypoints -> SMPL+H motion -> BVH, glb (all stages)",
                    run_capture_command);
}  // namespace skelformer::cli
