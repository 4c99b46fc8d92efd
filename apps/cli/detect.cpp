// `skelformer detect`: whole-body 2D keypoints (wholebody65) from one video or image folder per camera.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/io/openpose_json_writer.h"
#include "skelformer/io/video_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/render/mesh_render.h"

namespace {

using skelformer::MultiViewKeypoints2D;

// The per-keypoint agreement table (keypoint_agreement) on stdout.
void print_agreement(const MultiViewKeypoints2D& ours, const MultiViewKeypoints2D& theirs, double min_score) {
  const auto& layout = skelformer::get_layout(ours.layout);
  std::printf("%-20s %8s %10s %10s\n", "keypoint", "pairs", "median px", "p95 px");
  for (const auto& r : skelformer::keypoint_agreement(ours, theirs, min_score))
    std::printf("%-20s %8lld %10.1f %10.1f\n", layout.names[r.keypoint].c_str(), static_cast<long long>(r.pairs),
                r.median_px, r.p95_px);
}

void draw_person(skelformer::Image& img, const MultiViewKeypoints2D& kp, int64_t c, int64_t f,
                 std::array<uint8_t, 3> color, int radius) {
  if (c >= kp.cameras() || f >= kp.frames) return;
  const auto& layout = skelformer::get_layout(kp.layout);
  std::vector<float> xy, score;
  for (int64_t k = 0; k < kp.num_keypoints; ++k) {
    const float* v = kp.at(c, f, 0, k);
    xy.insert(xy.end(), {v[0], v[1]});
    score.push_back(v[2]);
  }
  auto pts = torch::from_blob(xy.data(), {kp.num_keypoints, 2}, torch::kFloat);
  auto conf = torch::from_blob(score.data(), {kp.num_keypoints}, torch::kFloat);
  skelformer::draw_keypoints(img, pts, conf, layout.edges, color, radius, 0.0);
}

// Every `every`-th frame of each video as a PNG with the detections (red) and the compared files (blue).
int64_t write_overlays(const std::vector<std::string>& videos, const MultiViewKeypoints2D& ours,
                       const MultiViewKeypoints2D* theirs, int64_t every, const std::string& dir) {
  std::filesystem::create_directories(dir);
  int64_t written = 0;
  for (size_t c = 0; c < videos.size(); ++c) {
    skelformer::VideoReader reader(videos[c]);
    cv::Mat bgr, rgb;
    for (int64_t f = 0; f < ours.frames && reader.read(bgr); ++f) {
      if (f % every != 0) continue;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      skelformer::Image img(rgb.cols, rgb.rows);
      for (int y = 0; y < rgb.rows; ++y)
        std::memcpy(img.at(0, y), rgb.ptr<uint8_t>(y), 3 * static_cast<size_t>(rgb.cols));
      if (theirs) draw_person(img, *theirs, static_cast<int64_t>(c), f, {40, 90, 230}, 5);
      draw_person(img, ours, static_cast<int64_t>(c), f, {230, 40, 40}, 3);
      skelformer::write_png(img, fmt::format("{}/{}_{:06d}.png", dir, reader.stem(), f));
      ++written;
    }
  }
  return written;
}

int run_detect(const std::vector<std::string>& args) {
  CLI::App app{"Detects wholebody65 2D keypoints (BlazePose + hand landmarks) in each camera's video.\n"
               "Writes <out>/<video stem>_json/ (OpenPose-style JSON per frame) and <out>/keypoints2d.npz."};
  std::vector<std::string> videos;
  std::string out, model = skelformer::DetectorOptions{}.pose_model,
              hand_model = skelformer::DetectorOptions{}.hand_model, models;
  bool no_hands = false, no_json = false;
  int64_t frames = 0;
  app.add_option("--videos", videos, "one video (mp4, avi, ...) or image folder per camera, frame-aligned")
      ->required()
      ->expected(1, -1);
  app.add_option("--out", out, "output directory")->required();
  app.add_option("--model", model, "pose landmark model")->check(CLI::IsMember({"lite", "full", "heavy"}))
      ->capture_default_str();
  app.add_flag("--no-hands", no_hands, "skip the hand landmark model (hand points come from the pose only)");
  app.add_option("--hand-model", hand_model, "hand landmark model")->check(CLI::IsMember({"full", "lite"}));
  app.add_option("--models", models,
                 "detector model directory (default: $SKELFORMER_MODELS, else <source>/models; "
                 "fill it once with scripts/fetch_models.sh)");
  app.add_option("--frames", frames, "process at most this many frames (0 = all)")->check(CLI::NonNegativeNumber);
  app.add_flag("--no-json", no_json, "write only the npz");
  std::vector<std::string> compare;
  std::string compare_layout = "body25b";
  int64_t overlay_every = 0;
  double compare_score = 0.3;
  app.add_option("--compare", compare,
                 "another tool's 2D keypoints of the same videos, one source per camera (e.g. OpenPose JSON "
                 "folders) or one 2D npz of every camera (e.g. synth's keypoints2d_wholebody65.npz): prints the "
                 "median pixel distance per keypoint")
      ->expected(1, -1);
  app.add_option("--compare-layout", compare_layout, "layout of the --compare files")->capture_default_str();
  app.add_option("--compare-score", compare_score, "scores above this count in the comparison")
      ->capture_default_str();
  app.add_option("--overlay", overlay_every,
                 "write every N-th frame of each video as <out>/overlay/<stem>_<frame>.png with the keypoints "
                 "(red; --compare files blue); 0 = none")
      ->check(CLI::NonNegativeNumber);
  if (int rc = skelformer::cli::parse_args(app, args); rc >= 0) return rc;

  skelformer::DetectorOptions opt;
  opt.models_dir = skelformer::resolve_models_dir(models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
  opt.pose_model = model;
  opt.hands = !no_hands;
  opt.hand_model = hand_model;
  MultiViewKeypoints2D theirs;
  if (!compare.empty()) {  // read (and fail on bad files) before the slow part
    const bool one_npz = compare.size() == 1 && std::filesystem::path(compare[0]).extension() == ".npz";
    SF_THROW_IF(compare.size() != videos.size() && !one_npz,
                "detect --compare: {} sources for {} videos (one per camera, or one 2D npz holding every camera)",
                compare.size(), videos.size());
    skelformer::Keypoints2DReadOptions ro;
    ro.layout = compare_layout;
    ro.output_layout = "wholebody65";
    theirs = skelformer::read_keypoints2d(compare, ro);
    SF_THROW_IF(theirs.cameras() != static_cast<int64_t>(videos.size()),
                "detect --compare {}: {} cameras, expected {} (one per video)", compare[0], theirs.cameras(),
                videos.size());
  }
  skelformer::WholeBodyDetector det(opt);
  auto kp = skelformer::detect_videos(det, videos, frames);

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  SF_THROW_IF(ec, "{}: cannot create output directory ({})", out, ec.message());
  std::string npz = (std::filesystem::path(out) / "keypoints2d.npz").string();
  skelformer::write_keypoints2d_npz(npz, kp);
  int64_t files = no_json ? 0 : skelformer::write_openpose_json_folders(kp, out);
  int64_t found = 0;
  for (int64_t c = 0; c < kp.cameras(); ++c)
    for (int64_t f = 0; f < kp.frames; ++f) found += kp.person_present(c, f, 0) ? 1 : 0;
  skelformer::log_info(fmt::format("detect: {} cameras x {} frames, person found in {} of {} views; wrote {}{}",
                                   kp.cameras(), kp.frames, found, kp.cameras() * kp.frames, npz,
                                   files ? fmt::format(" and {} JSON files", files) : ""));
  if (!compare.empty()) {
    skelformer::log_info(fmt::format("detect: agreement with {} ({} frames compared, scores > {})", compare_layout,
                                     std::min(kp.frames, theirs.frames), compare_score));
    print_agreement(kp, theirs, compare_score);
  }
  if (overlay_every > 0) {
    const std::string dir = (std::filesystem::path(out) / "overlay").string();
    int64_t n = write_overlays(videos, kp, compare.empty() ? nullptr : &theirs, overlay_every, dir);
    skelformer::log_info(fmt::format("detect: wrote {} overlay PNGs to {}", n, dir));
  }
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("detect", "2D whole-body keypoints (wholebody65) from videos: BlazePose + hands", run_detect);
