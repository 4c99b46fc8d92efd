// End to end: `capture` on the Pose2Sim demo (../shared/data; skipped with a message when it is absent).
#include "skelformer/pipeline/capture.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/keypoints3d_io.h"
#include "skelformer/io/motion_io.h"
#include "skelformer/io/trc_io.h"
#include "skelformer/io/video_io.h"

namespace fs = std::filesystem;

namespace skelformer {
namespace {

const fs::path kDemo = fs::path(SKELFORMER_SHARED_DATA) / "pose2sim-demo";
const fs::path kStatic = kDemo / "S00_P00_SingleParticipant" / "S00_P00_T00_StaticTrial";
const fs::path kBalancing = kDemo / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial";
const fs::path kCalib = kDemo / "S00_Calibration" / "Calib_qualisys.toml";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(SKELFORMER_BINARY_DIR) / "test_output" / name;
  fs::remove_all(d);
  return d;
}

CaptureOptions static_trial_options(const fs::path& out) {
  CaptureOptions o;
  o.calibration = kCalib.string();
  o.keypoints2d = {(kStatic / "pose").string()};
  o.layout = "body25b";
  o.fps = 60;
  o.out_dir = out.string();
  o.weights_path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);
  return o;
}

// Checks the folder's motion: a human-sized body standing on the floor (z = 0 in the Qualisys calibration).
void expect_sensible_body(const CapturePaths& P, const CaptureSummary& s) {
  const MotionSequence m = read_amass_npz(P.motion);
  ASSERT_EQ(m.num_frames(), s.frames);
  const BodyModel body = load_body_model("default");
  const at::Tensor v = shaped_vertices(body, m.betas.to(torch::kFloat).reshape({1, -1}));
  const double height = (v.select(2, 1).max() - v.select(2, 1).min()).item<double>();  // model frame: y up
  log_info(fmt::format("capture test: body height {:.3f} m", height));
  EXPECT_GT(height, 1.4);
  EXPECT_LT(height, 2.1);
  // Feet: the lowest of the ankle / foot joints (SMPL+H 7, 8, 10, 11) per frame, along the world's up (+z).
  const at::Tensor feet = m.joints.index_select(1, torch::tensor({7, 8, 10, 11}, torch::kLong)).select(2, 2);
  const at::Tensor lowest = std::get<0>(feet.min(1));
  const at::Tensor head = m.joints.select(1, 15).select(1, 2);
  log_info(fmt::format("capture test: lowest foot joint {:.3f} m, head joint {:.3f} m above z = 0 (median)",
                       lowest.median().item<double>(), head.median().item<double>()));
  EXPECT_LT(lowest.abs().max().item<double>(), 0.15);
  EXPECT_GT(head.median().item<double>(), 1.2);
  EXPECT_EQ(format_direction(s.scene.up), "+z");
  EXPECT_LT(std::abs(s.scene.floor_height), 0.15);
}

TEST(CaptureEndToEnd, StaticTrialOpenPoseJson) {
  if (!fs::exists(kStatic / "pose")) GTEST_SKIP() << "no " << kStatic << " (../shared/data absent)";
  const fs::path out = fresh_dir("capture_static");
  const CaptureOptions o = static_trial_options(out);
  const CaptureSummary s = run_capture(o);
  std::printf("%s", format_capture_summary(s).c_str());
  const CapturePaths P(out.string());
  for (const auto& f : {P.keypoints2d, P.keypoints3d, P.trc, P.motion, P.bvh, P.glb, P.summary})
    EXPECT_TRUE(fs::is_regular_file(f)) << f;
  EXPECT_FALSE(fs::exists(P.openpose_dir));  // JSON input: no JSON copy
  for (const auto& e : fs::directory_iterator(out))  // no staged or temporary file is left
    EXPECT_TRUE(e.path().filename().string().find("staged") == std::string::npos) << e.path();

  EXPECT_EQ(s.frames, 12);
  EXPECT_EQ(s.cameras, 4);
  EXPECT_GT(s.points_triangulated, 0.7 * s.points);
  EXPECT_LT(s.reprojection_median_px, 15.0);
  EXPECT_LT(s.keypoint_error_median_mm, 60.0);
  EXPECT_EQ(s.frames_valid, 12);
  expect_sensible_body(P, s);

  // The files: the npz's valid flags, the TRC's Pose2Sim names, the summary's fields.
  const Npz npz = read_npz(P.motion);
  ASSERT_TRUE(npz.count("valid"));
  EXPECT_EQ(npz.at("valid").shape, std::vector<int64_t>{12});
  for (int64_t v : npz.at("valid").to_ints()) EXPECT_EQ(v, 1);
  const TrcData trc = read_trc(P.trc);
  EXPECT_EQ(trc.frames, 12);
  EXPECT_NE(std::find(trc.markers.begin(), trc.markers.end(), "RHip"), trc.markers.end());
  const auto j = nlohmann::json::parse(read_file(P.summary));
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["scene"]["up"], std::vector<double>({0.0, 0.0, 1.0}));
  EXPECT_TRUE(j["stages"]["solve"]["ran"].get<bool>());
  EXPECT_FALSE(j["stages"]["detect"]["ms_per_4_camera_frame"].is_null());
  EXPECT_EQ(j["outputs"]["bvh"], P.bvh);
  EXPECT_EQ(j["outputs"]["glb"], P.glb);
  // The BVH is in the export frame: +Y up (cm), the floor at 0, so the pelvis stands about 0.9 m up.
  const std::string glb = read_file(P.glb);  // a glTF binary: magic, version 2, its length in the header
  ASSERT_GE(glb.size(), 12u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_EQ(glb[4], 2);
  EXPECT_EQ(static_cast<size_t>(static_cast<uint8_t>(glb[8]) | static_cast<uint8_t>(glb[9]) << 8 |
                                static_cast<uint8_t>(glb[10]) << 16 | static_cast<uint8_t>(glb[11]) << 24),
            glb.size());
  const BvhMotion bvh = read_bvh(P.bvh);
  ASSERT_EQ(bvh.num_frames, 12);
  const double pelvis_y = bvh.values[1] / 100;  // the root's Yposition, frame 0
  log_info(fmt::format("capture test: BVH pelvis height {:.3f} m", pelvis_y));
  EXPECT_GT(pelvis_y, 0.7);
  EXPECT_LT(pelvis_y, 1.2);

  // --from solve reruns with the folder's keypoints3d.npz (and without the filter), --from export likewise.
  CaptureOptions again = o;
  again.keypoints2d.clear();
  again.from = CaptureStage::kSolve;
  again.filter = false;
  const CaptureSummary s2 = run_capture(again);
  EXPECT_FALSE(s2.stages[0].ran);
  EXPECT_FALSE(s2.stages[1].ran);
  EXPECT_TRUE(s2.stages[2].ran);
  EXPECT_EQ(s2.filter, "off");
  EXPECT_EQ(s2.points_triangulated, s.points_triangulated);
  again.from = CaptureStage::kExport;
  const CaptureSummary s3 = run_capture(again);
  EXPECT_FALSE(s3.stages[2].ran);
  EXPECT_EQ(s3.frames_valid, 12);
  EXPECT_TRUE(fs::is_regular_file(P.bvh));
  EXPECT_TRUE(fs::is_regular_file(P.glb));

  // A missing input of --from is an error that names the file.
  fs::remove(P.keypoints3d);
  again.from = CaptureStage::kSolve;
  try {
    run_capture(again);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("keypoints3d.npz"), std::string::npos) << e.what();
  }
}

TEST(CaptureEndToEnd, FramesWithoutAPersonAreFilledOrHeld) {
  if (!fs::exists(kStatic / "pose")) GTEST_SKIP() << "no " << kStatic << " (../shared/data absent)";
  const fs::path out = fresh_dir("capture_gaps");
  CaptureOptions o = static_trial_options(out);
  run_capture(o);
  // Blank frames 3-4 (short: filled) and 9-11 (at the end: held) of the triangulation, then solve again.
  const CapturePaths P(out.string());
  Keypoints3D k = read_keypoints3d_npz(P.keypoints3d);
  for (int64_t t : {3, 4, 9, 10, 11})
    for (int64_t j = 0; j < k.num_keypoints; ++j) {
      k.confidence[t * k.num_keypoints + j] = 0;
      for (int d = 0; d < 3; ++d) k.keypoints[(t * k.num_keypoints + j) * 3 + d] = NAN;
      if (!k.reprojection_error.empty()) k.reprojection_error[t * k.num_keypoints + j] = NAN;
      if (!k.views_used.empty()) k.views_used[t * k.num_keypoints + j] = 0;
    }
  write_keypoints3d_npz(P.keypoints3d, k);
  o.from = CaptureStage::kSolve;
  const CaptureSummary s = run_capture(o);
  std::printf("%s", format_capture_summary(s).c_str());
  EXPECT_EQ(s.frames_valid, 7);
  EXPECT_EQ(s.frames_filled, 2);
  EXPECT_EQ(s.frames_held, 3);
  ASSERT_EQ(s.gaps.size(), 2u);
  EXPECT_EQ(s.gaps[0].begin, 3);
  EXPECT_TRUE(s.gaps[0].filled);
  EXPECT_EQ(s.gaps[1].hold_frame, 8);
  EXPECT_EQ(s.gaps[1].issues.at(0).first, FrameIssue::kNoPerson);
  const Npz npz = read_npz(P.motion);
  const auto valid = npz.at("valid").to_ints();
  EXPECT_EQ(valid, (std::vector<int64_t>{1, 1, 1, 0, 0, 1, 1, 1, 1, 0, 0, 0}));
  const MotionSequence m = read_amass_npz(P.motion);
  EXPECT_TRUE(torch::allclose(m.poses[9], m.poses[8]));
  EXPECT_TRUE(torch::isfinite(m.poses).all().item<bool>());
  EXPECT_TRUE(torch::isnan(m.keypoint_error[3]).item<bool>());
  const auto j = nlohmann::json::parse(read_file(P.summary));
  EXPECT_EQ(j["solve"]["gaps"][1]["action"], "held");
  EXPECT_EQ(j["solve"]["gaps"][1]["reasons"]["no person"], 3);
}

// The balancing trial's videos (100 frames x 4 cameras), detector included: about 35 s on one core
// (docs/capture.md). SKELFORMER_SKIP_VIDEO_TESTS=1 skips it.
TEST(CaptureEndToEnd, BalancingTrialVideos) {
  if (!fs::exists(kBalancing / "videos")) GTEST_SKIP() << "no " << kBalancing << " (../shared/data absent)";
  const char* skip = std::getenv("SKELFORMER_SKIP_VIDEO_TESTS");
  if (skip && std::string(skip) == "1") GTEST_SKIP() << "SKELFORMER_SKIP_VIDEO_TESTS=1";
  const fs::path models = fs::path(SKELFORMER_SOURCE_DIR) / "models";
  if (!fs::exists(models / "blazepose-detector.json")) GTEST_SKIP() << "no detector models (scripts/fetch_models.sh)";
  const fs::path out = fresh_dir("capture_videos");
  CaptureOptions o;
  o.calibration = kCalib.string();
  for (int c = 1; c <= 4; ++c) o.videos.push_back((kBalancing / "videos" / fmt::format("cam0{}.mp4", c)).string());
  o.out_dir = out.string();
  o.weights_path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);
  o.detector.models_dir = models.string();
  o.overlay.every = 1000;  // one overlay frame (frame 0) per camera
  const CaptureSummary s = run_capture(o);
  std::printf("%s", format_capture_summary(s).c_str());
  const CapturePaths P(out.string());
  for (const auto& f : {P.keypoints2d, P.keypoints3d, P.trc, P.motion, P.bvh, P.glb, P.summary})
    EXPECT_TRUE(fs::is_regular_file(f)) << f;
  EXPECT_TRUE(fs::is_directory(P.openpose_dir));
  // The overlay: one PNG per camera at the video's size (portrait, 1080 or 1088 x 1920), read from its IHDR chunk.
  for (int c = 1; c <= 4; ++c) {
    const VideoReader video(o.videos[c - 1]);
    const fs::path png = fs::path(P.overlay_dir) / fmt::format("cam0{}_000000.png", c);
    ASSERT_TRUE(fs::is_regular_file(png)) << png;
    const std::string b = read_file(png.string());
    ASSERT_GE(b.size(), 24u);
    EXPECT_EQ(b.substr(1, 3), "PNG");
    auto be32 = [&](size_t i) {
      return static_cast<uint32_t>(static_cast<uint8_t>(b[i])) << 24 | static_cast<uint32_t>(static_cast<uint8_t>(b[i + 1])) << 16 |
             static_cast<uint32_t>(static_cast<uint8_t>(b[i + 2])) << 8 | static_cast<uint32_t>(static_cast<uint8_t>(b[i + 3]));
    };
    EXPECT_EQ(be32(16), static_cast<uint32_t>(video.width())) << png;
    EXPECT_EQ(be32(20), static_cast<uint32_t>(video.height())) << png;
    EXPECT_EQ(video.height(), 1920);
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(P.overlay_dir), fs::directory_iterator()), 4);
  ASSERT_EQ(s.stages.size(), 5u);
  EXPECT_TRUE(s.stages[4].ran);
  EXPECT_EQ(s.frames, 100);
  EXPECT_GE(s.frames_valid, 85);  // 90 of 100 on this trial (docs/capture.md)
  expect_sensible_body(P, s);
}

}  // namespace
}  // namespace skelformer
