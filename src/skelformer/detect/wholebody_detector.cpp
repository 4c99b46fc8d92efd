// Whole-body detection with tracking, hands, and the wholebody65 mapping (wholebody_detector.h).
#include "skelformer/detect/wholebody_detector.h"

#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <mutex>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "skelformer/core/batch_parallel.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/video_io.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// BlazePose indices of the hand anchor points.
constexpr int kLeftWrist = 15, kRightWrist = 16, kLeftPinky = 17, kRightPinky = 18, kLeftIndex = 19,
              kRightIndex = 20;

std::array<float, 2> point(const at::Tensor& xy, int k) {
  return {xy[k][0].item<float>(), xy[k][1].item<float>()};
}

}  // namespace

std::string resolve_models_dir(const std::string& flag, const std::string& fallback) {
  std::string dir = flag;
  if (dir.empty()) {
    const char* env = std::getenv("SKELFORMER_MODELS");
    dir = env && *env ? env : fallback;
  }
  SF_THROW_IF(!std::filesystem::exists(std::filesystem::path(dir) / "blazepose-detector.json"),
              "no detector models in '{}' (run scripts/fetch_models.sh {} once, or pass --models DIR / set "
              "SKELFORMER_MODELS)",
              dir, dir);
  return dir;
}

WholeBodyDetector::WholeBodyDetector(const DetectorOptions& options) : opt_(options) {
  detector_ = std::make_unique<PoseDetector>(opt_.models_dir);
  landmarker_ = std::make_unique<PoseLandmarker>(opt_.models_dir, parse_pose_variant(opt_.pose_model),
                                                 opt_.heatmap_refine);
  if (opt_.hands) hands_ = std::make_unique<HandLandmarker>(opt_.models_dir, opt_.hand_model);
  body_map_ = layout_mapping(get_layout("blazepose33"), get_layout("wholebody65"));
}

WholeBodyDetector::~WholeBodyDetector() = default;

WholeBodyFrame WholeBodyDetector::process(const cv::Mat& bgr, PoseTrack& track) const {
  SF_THROW_IF(bgr.empty() || bgr.type() != CV_8UC3, "detect: expected an 8-bit BGR frame");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  WholeBodyFrame f;
  f.keypoints = torch::full({65, 3}, kNaN);
  f.keypoints.select(1, 2).zero_();

  // Landmarks in the tracked ROI; when there is no track, or the pose flag says the track lost the person,
  // the detector places a new ROI.
  auto try_roi = [&](const Roi& roi) {
    if (!roi.valid()) return false;
    PoseLandmarks lm = landmarker_->run(rgb, roi);
    f.roi = roi;
    if (lm.pose_score < opt_.min_pose_score) return false;
    f.person = true;
    f.pose = lm;
    return true;
  };
  bool found = track.active && try_roi(track.roi);
  if (!found) {
    ++track.redetections;
    auto dets = detector_->detect(rgb, opt_.min_detection_score);
    found = !dets.empty() && try_roi(dets[0].roi());
  }
  track.active = found;
  if (found) track.roi = f.pose.next_roi();
  if (!f.person) {
    track.active = false;
    return f;
  }

  // Body: BlazePose keypoints mapped by name, score = visibility.
  auto xy = f.pose.xy.accessor<float, 2>();
  auto vis = f.pose.visibility.accessor<float, 1>();
  auto K = f.keypoints.accessor<float, 2>();
  for (int k = 0; k < 65; ++k) {
    int b = body_map_[k];
    if (b < 0) continue;
    K[k][0] = xy[b][0], K[k][1] = xy[b][1], K[k][2] = vis[b];
  }

  // Hands: 21 points each on a crop placed from the pose's wrist, pinky and index points.
  if (hands_) {
    for (int side = 0; side < 2; ++side) {
      int wrist = side == 0 ? kLeftWrist : kRightWrist, pinky = side == 0 ? kLeftPinky : kRightPinky,
          index = side == 0 ? kLeftIndex : kRightIndex;
      if (vis[wrist] < opt_.min_wrist_visibility) continue;
      Roi roi = HandLandmarker::roi_from_pose(point(f.pose.xy, wrist), point(f.pose.xy, pinky),
                                              point(f.pose.xy, index));
      if (!roi.valid()) continue;
      HandLandmarks h = hands_->run(rgb, roi);
      (side == 0 ? f.left_hand_roi : f.right_hand_roi) = roi;
      (side == 0 ? f.left_hand_score : f.right_hand_score) = h.score;
      if (h.score < opt_.min_hand_score) continue;
      auto hxy = h.xy.accessor<float, 2>();
      int first = side == 0 ? 23 : 44;  // wholebody65: body 17 + feet 6, then left hand 21, right hand 21
      for (int j = 0; j < 21; ++j) K[first + j][0] = hxy[j][0], K[first + j][1] = hxy[j][1], K[first + j][2] = h.score;
    }
  }
  return f;
}

WholeBodyFrame WholeBodyDetector::detect_image(const cv::Mat& bgr) const {
  PoseTrack t;
  return process(bgr, t);
}

MultiViewKeypoints2D detect_videos(const WholeBodyDetector& det, const std::vector<std::string>& videos,
                                   int64_t max_frames) {
  SF_THROW_IF(videos.empty(), "detect: no videos given");
  std::vector<VideoReader> readers;
  int64_t frames = -1;
  for (const auto& v : videos) {
    readers.emplace_back(v);
    const auto& r = readers.back();
    if (r.rotation_deg() != 0) log_info(fmt::format("{}: rotated by {} degrees (metadata)", v, r.rotation_deg()));
    frames = frames < 0 ? r.frame_count() : std::min(frames, r.frame_count());
  }
  for (const auto& r : readers)
    if (r.frame_count() != frames)
      log_warn(fmt::format("{} has {} frames; using the first {} of every camera", r.path(), r.frame_count(), frames));
  if (max_frames > 0) frames = std::min(frames, max_frames);
  SF_THROW_IF(frames <= 0, "detect: the videos report no frames");

  MultiViewKeypoints2D out;
  out.resize(static_cast<int64_t>(videos.size()), frames, 1, 65);
  out.layout = "wholebody65";
  out.fps = readers[0].fps();
  for (size_t c = 0; c < readers.size(); ++c) out.camera_names[c] = readers[c].stem();

  // The cameras are independent (each has its own reader and track), so they run in parallel: one contiguous
  // group of cameras per thread, each group frame by frame (for_each_batch_part, single-threaded BLAS and
  // operators inside), instead of one camera after another with operator threading that these small graphs do
  // not use. Each camera sees the same frames in the same order as in a sequential run (the values agree up to
  // LibTorch's rounding, which differs inside a parallel region; docs/detect.md). delivered[c] is the number of
  // frames camera c produced; a camera that ends early stops every group at that frame, and a group that fails
  // stops the others (for_each_batch_part rethrows its error).
  const int64_t C = static_cast<int64_t>(readers.size());
  std::vector<PoseTrack> tracks(readers.size());
  std::vector<int64_t> delivered(readers.size(), 0);
  std::atomic<int64_t> limit{frames};
  std::atomic<bool> failed{false};
  std::atomic<int64_t> views_done{0};  // camera frames done; the progress bar shows views_done / C frames
  std::mutex progress_mutex;
  Progress progress("detect", frames, "frames");
  auto detect_group = [&](int64_t c0, int64_t c1) {
    cv::Mat frame;
    for (int64_t f = 0; f < limit.load() && !failed.load(); ++f) {
      for (int64_t c = c0; c < c1; ++c) {
        if (!readers[c].read(frame)) {
          log_warn(fmt::format("{} ended after {} frames", readers[c].path(), f));
          int64_t cur = limit.load();
          while (f < cur && !limit.compare_exchange_weak(cur, f)) {
          }
          return;
        }
        const WholeBodyFrame r = det.process(frame, tracks[c]);
        delivered[c] = f + 1;
        ++views_done;
        if (!r.person) continue;
        out.person_id(c, f, 0) = 0;
        at::Tensor k = r.keypoints.contiguous();
        std::copy(k.data_ptr<float>(), k.data_ptr<float>() + 65 * 3, out.at(c, f, 0, 0));
      }
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress.set(views_done.load() / C);
    }
  };
  auto run_group = [&](int64_t /*group*/, int64_t c0, int64_t c1) {
    try {
      detect_group(c0, c1);
    } catch (...) {
      failed = true;
      throw;
    }
  };
  if (for_each_batch_part(C, 1, run_group) == 0) run_group(0, 0, C);
  progress.finish();
  int64_t done = frames;
  for (int64_t d : delivered) done = std::min(done, d);
  if (done < frames) {
    // Keep only the frames every camera delivered, moved down in place ([C, F, P, K, 3] is camera-major, so each
    // camera's first `done` frames move to a lower offset), instead of into a second array of the whole capture;
    // the arrays keep their capacity (shrinking would copy them).
    const int64_t per_frame = out.persons * out.num_keypoints * 3;
    for (int64_t c = 1; c < C; ++c) {
      std::copy(out.data.begin() + c * frames * per_frame, out.data.begin() + (c * frames + done) * per_frame,
                out.data.begin() + c * done * per_frame);
      std::copy(out.person_ids.begin() + c * frames * out.persons,
                out.person_ids.begin() + (c * frames + done) * out.persons,
                out.person_ids.begin() + c * done * out.persons);
    }
    out.data.resize(static_cast<size_t>(C * done * per_frame));
    out.person_ids.resize(static_cast<size_t>(C * done * out.persons));
    out.frames = done;
  }
  return out;
}

}  // namespace skelformer
