// Whole-body 2D keypoints (wholebody65) from images and videos: BlazePose person detection, landmarks with ROI
// tracking from frame to frame (re-detection when the pose flag drops), and hand landmarks on crops placed
// from BlazePose's wrist, pinky and index points.
//
// Output per frame: [65, 3] float (x, y, score), wholebody65 order, pixels in the project convention. A
// keypoint the detector lacks (small toes) or did not find is (NaN, NaN, 0). Body scores are BlazePose's
// visibility; hand scores the hand model's presence flag (hands below min_hand_score are left absent, and then
// the pose's own knuckle points fill left/right_index1, pinky1, thumb2).
#pragma once

#include <ATen/Tensor.h>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

#include "skelformer/detect/blazepose.h"
#include "skelformer/keypoints/keypoints2d.h"

namespace skelformer {

struct DetectorOptions {
  std::string models_dir;              // holds blazepose-*.json/.bin, handlandmark-*.json/.bin
  std::string pose_model = "heavy";    // lite | full | heavy (the default: the most accurate, docs/detect.md)
  bool hands = true;
  std::string hand_model = "full";     // full | lite
  float min_detection_score = 0.5f;    // person detector
  float min_pose_score = 0.5f;         // landmark model's pose flag; below it the track is lost
  float min_hand_score = 0.5f;
  float min_wrist_visibility = 0.1f;   // hands whose wrist is less visible are not run
  bool heatmap_refine = true;
};

/// Resolves the models directory: `flag` when not empty, else $SKELFORMER_MODELS, else `fallback`. Throws
/// Error when the chosen directory lacks blazepose-detector.json, saying how to fetch the models.
std::string resolve_models_dir(const std::string& flag, const std::string& fallback);

/// Tracking state of one camera (one person).
struct PoseTrack {
  Roi roi;
  bool active = false;
  int64_t redetections = 0;  // how often the detector ran
};

/// Per-frame details, for tests and drawing.
struct WholeBodyFrame {
  at::Tensor keypoints;            // [65, 3] (x, y, score); absent = (NaN, NaN, 0)
  bool person = false;
  PoseLandmarks pose;              // defined when person
  Roi roi, left_hand_roi, right_hand_roi;
  float left_hand_score = 0, right_hand_score = 0;
};

class WholeBodyDetector {
 public:
  explicit WholeBodyDetector(const DetectorOptions& options);
  ~WholeBodyDetector();

  /// One frame (8-bit BGR, as OpenCV reads it) of the camera whose state is `track` (updated).
  WholeBodyFrame process(const cv::Mat& bgr, PoseTrack& track) const;
  /// One still image, no tracking.
  WholeBodyFrame detect_image(const cv::Mat& bgr) const;

  const DetectorOptions& options() const { return opt_; }

 private:
  DetectorOptions opt_;
  std::unique_ptr<PoseDetector> detector_;
  std::unique_ptr<PoseLandmarker> landmarker_;
  std::unique_ptr<HandLandmarker> hands_;
  std::vector<int> body_map_;  // [65] blazepose33 index per wholebody65 keypoint, -1 = none
};

/// Runs `det` over videos or image folders (one per camera), frame-aligned: frame f of every camera, for
/// min(frame counts) frames (at most max_frames when > 0). Shows a progress bar (frames/s). Camera names are
/// the video stems. Result: layout wholebody65, P = 1, person_ids 0 where a person was found.
MultiViewKeypoints2D detect_videos(const WholeBodyDetector& det, const std::vector<std::string>& videos,
                                   int64_t max_frames = 0);

}  // namespace skelformer
