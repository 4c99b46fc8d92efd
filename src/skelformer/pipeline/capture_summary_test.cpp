#include "skelformer/pipeline/capture_summary.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "skelformer/core/check.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/pipeline/capture.h"
#include "skelformer/pipeline/capture_scene.h"

namespace skelformer {
namespace {

TEST(CaptureSummary, JsonHoldsEveryField) {
  CaptureSummary s;
  s.input = "videos";
  s.layout = "wholebody65";
  s.frames = 100;
  s.cameras = 2;
  s.fps = 50;
  s.stages = {{"detect", true, 2.0, true}, {"triangulate", true, 0.1, true}, {"solve", true, 1.0, false},
              {"export", false, 0.0, false}};
  s.points = 6500;
  s.points_triangulated = 5000;
  s.reprojection_median_px = 4.5;
  s.reprojection_p95_px = 11.0;
  s.filtered = true;
  s.filter = "Butterworth";
  s.keypoint_error_median_mm = 21.0;
  s.keypoint_error_p95_mm = 35.0;
  s.frames_valid = 90;
  s.frames_filled = 4;
  s.frames_held = 6;
  FrameGap g;
  g.begin = 10;
  g.end = 14;
  g.filled = true;
  g.issues = {{FrameIssue::kNoPerson, 3}, {FrameIssue::kFewKeypoints, 1}};
  FrameGap h;
  h.begin = 94;
  h.end = 100;
  h.hold_frame = 93;
  h.issues = {{FrameIssue::kPoorFit, 6}};
  s.gaps = {g, h};
  s.scene.up = torch::tensor({0.0, 0.0, 1.0}, torch::kDouble);
  s.scene.up_source = "cameras";
  s.scene.camera_up = s.scene.up;
  s.scene.floor_height = 0.05;
  s.scene.floor_estimated = true;
  s.outputs = {{"motion", "out/motion.npz"}, {"summary", "out/summary.json"}};

  // 2 cameras: detect's 20 ms per frame is 40 ms per 4-camera frame; solve does not scale with cameras.
  EXPECT_NEAR(s.ms_per_frame(s.stages[0]), 20.0, 1e-12);
  EXPECT_NEAR(s.ms_per_4_camera_frame(s.stages[0]), 40.0, 1e-12);
  EXPECT_NEAR(s.ms_per_4_camera_frame(s.stages[2]), 10.0, 1e-12);
  EXPECT_TRUE(std::isnan(s.ms_per_frame(s.stages[3])));

  const auto j = nlohmann::json::parse(capture_summary_json(s));
  EXPECT_EQ(j["frames"], 100);
  EXPECT_EQ(j["cameras"], 2);
  EXPECT_DOUBLE_EQ(j["fps"].get<double>(), 50.0);
  for (const char* st : {"detect", "triangulate", "solve", "export"}) {
    ASSERT_TRUE(j["stages"].contains(st)) << st;
    for (const char* f : {"ran", "seconds", "ms_per_frame", "ms_per_4_camera_frame"})
      EXPECT_TRUE(j["stages"][st].contains(f)) << st << " " << f;
  }
  EXPECT_NEAR(j["stages"]["detect"]["ms_per_4_camera_frame"].get<double>(), 40.0, 1e-9);
  EXPECT_TRUE(j["stages"]["export"]["seconds"].is_null());
  EXPECT_NEAR(j["triangulation"]["triangulated_share"].get<double>(), 5000.0 / 6500, 1e-12);
  EXPECT_DOUBLE_EQ(j["triangulation"]["reprojection_error_median_px"].get<double>(), 4.5);
  EXPECT_DOUBLE_EQ(j["triangulation"]["reprojection_error_p95_px"].get<double>(), 11.0);
  EXPECT_DOUBLE_EQ(j["solve"]["keypoint_error_median_mm"].get<double>(), 21.0);
  EXPECT_EQ(j["solve"]["frames_valid"], 90);
  EXPECT_EQ(j["solve"]["frames_filled"], 4);
  EXPECT_EQ(j["solve"]["frames_held"], 6);
  ASSERT_EQ(j["solve"]["gaps"].size(), 2u);
  EXPECT_EQ(j["solve"]["gaps"][0]["first_frame"], 10);
  EXPECT_EQ(j["solve"]["gaps"][0]["last_frame"], 13);
  EXPECT_EQ(j["solve"]["gaps"][0]["action"], "filled");
  EXPECT_EQ(j["solve"]["gaps"][0]["reasons"]["no person"], 3);
  EXPECT_EQ(j["solve"]["gaps"][1]["action"], "held");
  EXPECT_EQ(j["solve"]["gaps"][1]["held_frame"], 93);
  EXPECT_EQ(j["scene"]["up"], std::vector<double>({0.0, 0.0, 1.0}));
  EXPECT_TRUE(j["scene"]["body_up"].is_null());
  EXPECT_DOUBLE_EQ(j["scene"]["floor_height_m"].get<double>(), 0.05);
  EXPECT_EQ(j["filter"]["on"], true);
  EXPECT_EQ(j["outputs"]["motion"], "out/motion.npz");

  const std::string text = format_capture_summary(s);
  for (const char* part : {"100 frames", "detect", "ms/4-cam frame", "median 4.50 px", "frames 10-13", "held (frame 93)",
                           "up +z", "out/motion.npz"})
    EXPECT_NE(text.find(part), std::string::npos) << part << "\n" << text;
}

// Cameras around a person, looking at the centre, tilted down by 10 degrees, in a Z-up world.
std::vector<Camera> ring_of_cameras(int n) {
  std::vector<Camera> cams;
  for (int i = 0; i < n; ++i) {
    const double yaw = 2 * 3.14159265358979323846 * i / n, tilt = 10 * 3.14159265358979323846 / 180;
    const Eigen::Vector3d c(3 * std::cos(yaw), 3 * std::sin(yaw), 1.5);
    const Eigen::Vector3d fwd = Eigen::Vector3d(-std::cos(yaw) * std::cos(tilt), -std::sin(yaw) * std::cos(tilt),
                                                -std::sin(tilt));
    const Eigen::Vector3d right = fwd.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d down = fwd.cross(right);
    Camera cam;
    cam.name = "cam" + std::to_string(i);
    cam.R.row(0) = right.transpose();
    cam.R.row(1) = down.transpose();
    cam.R.row(2) = fwd.transpose();
    cam.t = -cam.R * c;
    cams.push_back(cam);
  }
  return cams;
}

Keypoints3D standing_person(int frames, double floor) {
  Keypoints3D k;
  k.layout = "coco17";
  k.fps = 30;
  k.frames = frames;
  k.num_keypoints = 17;
  k.keypoints.assign(static_cast<size_t>(frames * 17 * 3), NAN);
  k.confidence.assign(static_cast<size_t>(frames * 17), 0.f);
  const auto& layout = get_layout("coco17");
  auto set = [&](int t, const std::string& name, double x, double y, double z) {
    const int j = layout.index(name);
    k.keypoints[(t * 17 + j) * 3] = static_cast<float>(x);
    k.keypoints[(t * 17 + j) * 3 + 1] = static_cast<float>(y);
    k.keypoints[(t * 17 + j) * 3 + 2] = static_cast<float>(z);
    k.confidence[t * 17 + j] = 0.9f;
  };
  for (int t = 0; t < frames; ++t) {
    set(t, "nose", 0.1, 0.0, floor + 1.6);
    set(t, "left_eye", 0.08, 0.03, floor + 1.65);
    set(t, "left_ankle", 0.0, 0.1, floor + 0.08 + (t % 3) * 0.01);
    set(t, "right_ankle", 0.0, -0.1, floor + 0.08 + (t % 5 == 0 ? 0.2 : 0.0));
    set(t, "left_hip", 0.0, 0.1, floor + 0.9);
  }
  return k;
}

TEST(CaptureScene, UpFromCamerasAndBodyIsSnappedToTheAxis) {
  const auto cams = ring_of_cameras(4);
  const at::Tensor cu = camera_up_direction(cams);
  EXPECT_NEAR(cu[2].item<double>(), 1.0, 1e-9);  // the tilts cancel around the ring
  auto tilted = ring_of_cameras(1);              // one camera: its up is 10 degrees off z
  EXPECT_NEAR(camera_up_direction(tilted)[2].item<double>(), std::cos(10 * 3.14159265358979323846 / 180), 1e-9);

  const Keypoints3D k = standing_person(20, 0.02);
  const at::Tensor bu = body_up_direction(k);
  ASSERT_TRUE(bu.defined());
  EXPECT_GT(bu[2].item<double>(), 0.99);

  const CaptureScene s = estimate_capture_scene(tilted, k, "auto", true);
  EXPECT_EQ(format_direction(s.up), "+z");
  EXPECT_NE(s.up_source.find("cameras + body"), std::string::npos) << s.up_source;
  EXPECT_NEAR(s.floor_height, 0.02 + 0.08, 1e-6);  // the ankles' lowest per frame, 5th percentile
  EXPECT_TRUE(s.floor_estimated);

  const CaptureScene given = estimate_capture_scene(tilted, k, "-y", false);
  EXPECT_EQ(format_direction(given.up), "-y");
  EXPECT_EQ(given.floor_height, 0.0);
  EXPECT_FALSE(given.floor_estimated);
  EXPECT_THROW(estimate_capture_scene(tilted, k, "up", true), Error);

  // A Y-up world: cameras and body agree on +y.
  std::vector<Camera> yup = ring_of_cameras(3);
  Eigen::Matrix3d z_to_y;  // world (x, y, z) -> (x, z, -y): +z becomes +y
  z_to_y << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  for (auto& c : yup) c.R = c.R * z_to_y.transpose();
  EXPECT_EQ(format_direction(estimate_capture_scene(yup, Keypoints3D{}, "auto", false).up), "+y");
}

TEST(CaptureScene, FrameIssuesFromTheKeypoints) {
  // nose, left_eye, left_ankle, right_ankle, left_hip: 3 torso/limb points, both legs (ankles).
  Keypoints3D k = standing_person(5, 0.0);
  const auto& layout = get_layout("coco17");
  auto drop = [&](int t, const char* name) { k.confidence[17 * t + layout.index(name)] = 0; };
  drop(1, "left_hip");                                         // frame 1: 2 left
  drop(2, "right_ankle");                                      // frame 2: the right leg is missing
  for (int j = 0; j < 17; ++j) k.confidence[17 * 3 + j] = 0;  // frame 3: nobody
  for (const char* n : {"left_ankle", "right_ankle", "left_hip"}) drop(4, n);  // frame 4: only the face
  const auto issues = keypoint_frame_issues(k, 3);
  EXPECT_EQ(issues[0], FrameIssue::kNone);
  EXPECT_EQ(issues[1], FrameIssue::kFewKeypoints);
  EXPECT_EQ(issues[2], FrameIssue::kFewKeypoints);
  EXPECT_EQ(issues[3], FrameIssue::kNoPerson);
  EXPECT_EQ(issues[4], FrameIssue::kFewKeypoints);
  EXPECT_EQ(keypoint_frame_issues(k, 2, false)[2], FrameIssue::kNone);  // legs not required
}

}  // namespace
}  // namespace skelformer
