// The capture against a synthetic studio's truth (studio_benchmark.h): a built-in motion rendered by four
// cameras and captured with the detector (skipped with a message when the models are absent), and the report.
#include "skelformer/pipeline/studio_benchmark.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/synth/studio.h"

namespace fs = std::filesystem;

namespace skelformer {
namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(SKELFORMER_BINARY_DIR) / "test_output" / name;
  fs::remove_all(d);
  return d;
}

int index_of(const std::vector<std::string>& names, const std::string& n) {
  auto it = std::find(names.begin(), names.end(), n);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

TEST(StudioBenchmark, ACapturedWalkLiesNearItsTruthAndTheReportNamesEveryKeypoint) {
  const fs::path models = fs::path(SKELFORMER_SOURCE_DIR) / "models";
  if (!fs::exists(models / "blazepose-detector.json")) GTEST_SKIP() << "no detector models (scripts/fetch_models.sh)";
  const BodyModel body = load_body_model("default");
  MotionSequence m = procedural_motion("walk", 12, 30.0);
  m.betas = torch::zeros({body.num_betas()}, torch::kDouble);
  StudioBenchmarkOptions o;
  o.studio.rig.width = 960;
  o.studio.rig.height_px = 540;
  o.capture.detector.models_dir = models.string();
  o.capture.weights_path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);
  o.work_dir = fresh_dir("studio_benchmark").string();
  const auto r = run_studio_benchmark(body, m, "walk", o);

  EXPECT_EQ(r.frames, 12);
  EXPECT_GE(r.valid_frames, 10);
  EXPECT_GT(r.triangulated_share, 0.5);
  // A capture in the wrong frame, shifted by a frame or of another body is decimetres off; the pipeline on a
  // rendered walk is a few centimetres off (docs/synth.md).
  EXPECT_LT(r.mpvpe_mm, 80.0);
  EXPECT_LT(r.mpjpe_body_mm, 80.0);
  EXPECT_LE(r.pa_mpvpe_mm, r.mpvpe_mm + 1e-6);
  EXPECT_GE(r.mpvpe_all_frames_mm, 0.0);
  const auto& names = get_layout("wholebody65").names;
  ASSERT_EQ(r.keypoint_names, names);
  ASSERT_EQ(r.detection_error_mm.size(), names.size());
  const int hip = index_of(names, "left_hip"), small_toe = index_of(names, "left_small_toe");
  ASSERT_GE(hip, 0);
  EXPECT_TRUE(std::isfinite(r.detection_error_mm[hip]));
  EXPECT_LT(r.detection_error_mm[hip], 120.0);
  EXPECT_LE(r.detection_offset_mm[hip], r.detection_error_mm[hip] * 3);
  EXPECT_TRUE(std::isfinite(r.fitted_keypoint_error_mm[hip]));
  if (small_toe >= 0) EXPECT_TRUE(std::isnan(r.detection_error_mm[small_toe]));  // BlazePose has no small toe
  // The images are removed, the capture kept; a second run into the same folder is refused.
  EXPECT_FALSE(fs::exists(fs::path(o.work_dir) / "walk" / "studio" / "cam01"));
  EXPECT_TRUE(fs::exists(fs::path(o.work_dir) / "walk" / "capture" / "motion.npz"));
  EXPECT_THROW(run_studio_benchmark(body, m, "walk", o), Error);

  const std::string md = studio_benchmark_markdown({r}, "test");
  EXPECT_NE(md.find("| walk | 12 |"), std::string::npos);
  EXPECT_NE(md.find("left_hip"), std::string::npos);
  const std::string csv = studio_benchmark_csv({r});
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + static_cast<long>(names.size()));
  const std::string png = (fs::path(o.work_dir) / "plot.png").string();
  write_studio_benchmark_plot(r, png);
  EXPECT_GT(fs::file_size(png), 1000u);
}

TEST(StudioBenchmark, TheMeanSkipsKeypointsAClipNeverSaw) {
  StudioBenchmarkResult a, b;
  a.name = "a", b.name = "b";
  a.frames = 10, b.frames = 30;
  a.valid_frames = 10, b.valid_frames = 20;
  a.mpvpe_mm = 20, b.mpvpe_mm = 40;
  a.keypoint_names = b.keypoint_names = {"nose", "left_hip"};
  a.detection_error_mm = {10, NAN};
  b.detection_error_mm = {30, 50};
  a.detection_offset_mm = b.detection_offset_mm = {1, 2};
  a.fitted_keypoint_error_mm = b.fitted_keypoint_error_mm = {3, 4};
  const auto m = mean_studio_result({a, b});
  EXPECT_EQ(m.name, "mean");
  EXPECT_EQ(m.frames, 40);
  EXPECT_EQ(m.valid_frames, 30);
  EXPECT_DOUBLE_EQ(m.mpvpe_mm, 30.0);
  EXPECT_DOUBLE_EQ(m.detection_error_mm[0], 20.0);
  EXPECT_DOUBLE_EQ(m.detection_error_mm[1], 50.0);  // only b saw it
  const std::string md = studio_benchmark_markdown({a, b}, "two");
  EXPECT_NE(md.find("| mean | 40 | 30 |"), std::string::npos);
}

}  // namespace
}  // namespace skelformer
