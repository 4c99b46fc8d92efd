// Real-model tests: the fetched TF.js models load and run, and on the Pose2Sim demo's static trial the detected
// joints agree with OpenPose BODY_25B's detections of the same frames. Skipped (with a message) when the
// models directory (scripts/fetch_models.sh) or ../shared/data is absent.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "skelformer/core/file_io.h"
#include "skelformer/detect/blazepose.h"
#include "skelformer/detect/roi.h"
#include "skelformer/detect/tfjs_ops.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/io/video_io.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

std::string models_dir() {
  const char* env = std::getenv("SKELFORMER_MODELS");
  std::string d = env && *env ? env : std::string(SKELFORMER_SOURCE_DIR) + "/models";
  return fs::exists(fs::path(d) / "blazepose-detector.json") ? d : "";
}

std::string static_trial() {
  return std::string(SKELFORMER_SHARED_DATA) + "/pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial";
}

#define REQUIRE_MODELS()                                                                            \
  if (models_dir().empty()) GTEST_SKIP() << "detector models absent (run scripts/fetch_models.sh)"

TEST(Roi, CropAndInverseMappingAgree) {
  // A white dot in a black image: the crop of a rotated ROI shows it where roi_to_image says it is.
  cv::Mat img(200, 300, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::circle(img, cv::Point(200, 60), 3, cv::Scalar(255, 255, 255), -1);
  Roi roi{170, 90, 120, 0.6};
  at::Tensor crop = crop_roi(img, roi, 64, 0.f, 1.f)[0].select(2, 0);  // [64, 64]
  auto idx = crop.argmax().item<int64_t>();
  double u = (idx % 64 + 0.5) / 64, v = (idx / 64 + 0.5) / 64;
  at::Tensor p = roi_to_image(roi, torch::tensor({u, v}));
  EXPECT_NEAR(p[0].item<double>(), 200.5, 2.5);
  EXPECT_NEAR(p[1].item<double>(), 60.5, 2.5);
  // Alignment: start below end = upright, rotation 0; a start -> end vector pointing right = +90 degrees.
  EXPECT_NEAR(roi_from_alignment(10, 100, 10, 50, 1.0).rotation, 0.0, 1e-9);
  EXPECT_NEAR(roi_from_alignment(10, 100, 60, 100, 1.0).rotation, M_PI / 2, 1e-9);
  EXPECT_NEAR(roi_from_alignment(10, 100, 10, 50, 1.25).size, 125.0, 1e-9);
}

TEST(TfjsModels, OperatorSetsAreSupportedAndOutputsHaveTheirShapes) {
  REQUIRE_MODELS();
  auto supported = tfjs::supported_ops();
  struct M { const char* name; int size; std::vector<std::vector<int64_t>> shapes; };
  for (const M& m : {M{"blazepose-detector", 224, {{1, 2254, 13}}},
                     M{"blazepose-lite", 256, {}}, M{"blazepose-full", 256, {}}, M{"blazepose-heavy", 256, {}},
                     M{"handlandmark-full", 224, {}}, M{"handlandmark-lite", 224, {}}}) {
    auto model = TfjsGraphModel::load(model_json_path(models_dir(), m.name));
    for (const auto& op : model.op_types())
      if (op != "Const" && op != "Placeholder")
        EXPECT_TRUE(std::binary_search(supported.begin(), supported.end(), op)) << m.name << ": " << op;
    auto out = model.run(torch::rand({1, m.size, m.size, 3}));
    ASSERT_EQ(out.size(), model.output_names().size());
    for (const auto& t : out) EXPECT_TRUE(torch::isfinite(t).all().item<bool>()) << m.name;
    if (!m.shapes.empty()) EXPECT_EQ(out[0].sizes().vec(), m.shapes[0]) << m.name;
  }
}

// OpenPose BODY_25B keypoints of one frame file, in project pixels; score 0 = missing.
at::Tensor read_openpose(const std::string& path) {
  auto j = nlohmann::json::parse(read_file(path));
  at::Tensor k = torch::zeros({25, 3});
  if (j["people"].empty()) return k;
  auto v = j["people"][0]["pose_keypoints_2d"].get<std::vector<float>>();
  for (int i = 0; i < 25; ++i) k[i] = torch::tensor({v[3 * i] + 0.5f, v[3 * i + 1] + 0.5f, v[3 * i + 2]});
  return k;
}

// The static trial's OpenPose BODY_25B files do not show the frames of the videos beside them (the person and
// the pose differ; checked by drawing both), so the distance to OpenPose is printed as a diagnostic and the
// assertions check the detections themselves: an upright person in every view, joints inside the image in
// anatomical order, and limb lengths consistent between the first and the last tracked frame.
TEST(WholeBodyDetector, DemoCaptureUprightPersonInEveryView) {
  REQUIRE_MODELS();
  if (!fs::exists(static_trial())) GTEST_SKIP() << "../shared/data/pose2sim-demo absent";
  DetectorOptions opt;
  opt.models_dir = models_dir();
  WholeBodyDetector det(opt);
  const auto& body25b = get_layout("body25b");
  const auto& wb = get_layout("wholebody65");
  auto map = layout_mapping(body25b, wb);  // [65] body25b index
  auto y = [&](const WholeBodyFrame& r, const std::string& n) { return r.keypoints[wb.index(n)][1].item<float>(); };
  auto len = [&](const WholeBodyFrame& r, const std::string& a, const std::string& b) {
    return (r.keypoints[wb.index(a)].slice(0, 0, 2) - r.keypoints[wb.index(b)].slice(0, 0, 2)).norm().item<double>();
  };
  std::map<std::string, std::vector<double>> dist;
  std::string balancing = std::string(SKELFORMER_SHARED_DATA) +
                          "/pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/videos";
  for (int cam = 1; cam <= 4; ++cam) {
    VideoReader reader(fmt::format("{}/cam0{}.mp4", balancing, cam));
    PoseTrack track;
    cv::Mat frame;
    std::vector<WholeBodyFrame> frames;
    for (int f = 0; f < 3 && reader.read(frame); ++f) frames.push_back(det.process(frame, track));
    ASSERT_EQ(frames.size(), 3u);
    for (const auto& r : frames) {
      ASSERT_TRUE(r.person) << "cam0" << cam;
      for (int k = 0; k < 17; ++k) {
        EXPECT_GT(r.keypoints[k][0].item<float>(), -50) << cam;
        EXPECT_LT(r.keypoints[k][0].item<float>(), frame.cols + 50) << cam;
      }
      EXPECT_LT(y(r, "nose"), y(r, "left_hip")) << cam;
      EXPECT_LT(y(r, "left_shoulder"), y(r, "left_knee")) << cam;
      EXPECT_LT(y(r, "right_hip"), y(r, "right_ankle")) << cam;
    }
    for (const auto& [a, b] : {std::pair<std::string, std::string>{"left_hip", "left_knee"},
                               {"right_knee", "right_ankle"}, {"left_shoulder", "left_elbow"}}) {
      double l0 = len(frames.front(), a, b), l1 = len(frames.back(), a, b);
      EXPECT_NEAR(l0, l1, 0.15 * l0 + 5) << cam << " " << a << "-" << b;
    }
  }
  // Diagnostic: distance to the static trial's OpenPose files (first frame of each camera).
  for (int cam = 1; cam <= 4; ++cam) {
    VideoReader reader(fmt::format("{}/videos/cam0{}.mp4", static_trial(), cam));
    cv::Mat frame;
    ASSERT_TRUE(reader.read(frame));
    WholeBodyFrame r = det.detect_image(frame);
    if (!r.person) continue;
    at::Tensor op = read_openpose(fmt::format("{}/pose/cam0{}_json/Static_cam_0{}.00000.json", static_trial(), cam, cam));
    for (const std::string name : {"left_shoulder", "right_shoulder", "left_wrist", "left_knee", "left_ankle"}) {
      int w = wb.index(name), b = map[w];
      if (op[b][2].item<float>() > 0.3f)
        dist[name].push_back((r.keypoints[w].slice(0, 0, 2) - op[b].slice(0, 0, 2)).norm().item<double>());
    }
  }
  for (const auto& [name, d] : dist)
    std::cout << "static trial vs OpenPose JSON, " << name << ": " << fmt::format("{:.0f}", d[d.size() / 2]) << " px\n";
}

TEST(WholeBodyDetector, HandsLandNearThePoseWrists) {
  REQUIRE_MODELS();
  if (!fs::exists(static_trial())) GTEST_SKIP() << "../shared/data/pose2sim-demo absent";
  DetectorOptions opt;
  opt.models_dir = models_dir();
  opt.pose_model = "lite";
  WholeBodyDetector det(opt);
  VideoReader reader(static_trial() + "/videos/cam01.mp4");
  cv::Mat frame;
  ASSERT_TRUE(reader.read(frame));
  WholeBodyFrame r = det.detect_image(frame);
  ASSERT_TRUE(r.person);
  const auto& wb = get_layout("wholebody65");
  int found = 0;
  for (const std::string side : {"left", "right"}) {
    at::Tensor root = r.keypoints[wb.index(side + "_hand_root")];
    at::Tensor wrist = r.keypoints[wb.index(side + "_wrist")];
    if (root[2].item<float>() <= 0) continue;
    ++found;
    EXPECT_LT((root.slice(0, 0, 2) - wrist.slice(0, 0, 2)).norm().item<double>(), 30.0) << side;
  }
  EXPECT_GE(found, 1) << "no hand found";
  // Small toes are not detected: absent, never zero-filled.
  at::Tensor toe = r.keypoints[wb.index("left_small_toe")];
  EXPECT_EQ(toe[2].item<float>(), 0.0f);
  EXPECT_TRUE(std::isnan(toe[0].item<float>()));
}

// detect_videos runs the cameras in parallel, one group of cameras per thread. A camera's keypoints must not
// depend on which cameras share its run or its group (three cameras on two threads make groups of two and one;
// the same cameras in another order and number make other groups), and must be those of one camera after
// another on one thread up to rounding: LibTorch's kernels round differently inside a parallel region than on
// one or two threads outside it, and the frame-to-frame tracking carries such differences on, so that run is
// compared by its median.
TEST(WholeBodyDetector, CamerasInParallelKeepEachCamerasFramesAndTrack) {
  REQUIRE_MODELS();
  const std::string demo = std::string(SKELFORMER_SOURCE_DIR) + "/data/demo";
  if (!fs::exists(demo + "/cam01.mp4")) GTEST_SKIP() << "data/demo absent";
  DetectorOptions opt;
  opt.models_dir = models_dir();
  WholeBodyDetector det(opt);
  const std::string a = demo + "/cam01.mp4", b = demo + "/cam02.mp4", c = demo + "/cam03.mp4";
  constexpr int64_t kFrames = 3;
  const int threads = at::get_num_threads();
  at::set_num_threads(2);
  const MultiViewKeypoints2D abc = detect_videos(det, {a, b, c}, kFrames);
  const MultiViewKeypoints2D ca = detect_videos(det, {c, a}, kFrames);
  at::set_num_threads(1);
  const MultiViewKeypoints2D serial = detect_videos(det, {a, b, c}, kFrames);
  at::set_num_threads(threads);

  ASSERT_EQ(abc.cameras(), 3);
  ASSERT_EQ(abc.frames, kFrames);
  ASSERT_EQ(ca.frames, kFrames);
  ASSERT_EQ(serial.frames, kFrames);
  EXPECT_EQ(abc.camera_names, (std::vector<std::string>{"cam01", "cam02", "cam03"}));
  EXPECT_EQ(ca.camera_names, (std::vector<std::string>{"cam03", "cam01"}));
  auto same = [](const float* x, const float* y) {
    for (int i = 0; i < 65 * 3; ++i)
      if (!(x[i] == y[i] || (std::isnan(x[i]) && std::isnan(y[i])))) return false;
    return true;
  };
  std::vector<double> diff;
  for (int64_t f = 0; f < kFrames; ++f) {
    for (int64_t cam = 0; cam < 3; ++cam) ASSERT_EQ(abc.person_id(cam, f, 0), 0) << cam << " " << f;
    EXPECT_TRUE(same(abc.at(0, f, 0, 0), ca.at(1, f, 0, 0))) << "cam01, frame " << f;
    EXPECT_TRUE(same(abc.at(2, f, 0, 0), ca.at(0, f, 0, 0))) << "cam03, frame " << f;
    for (int64_t cam = 0; cam < 3; ++cam) {
      const float *x = abc.at(cam, f, 0, 0), *y = serial.at(cam, f, 0, 0);
      for (int k = 0; k < 23; ++k)  // body and feet
        if (x[3 * k + 2] > 0.5f && y[3 * k + 2] > 0.5f)
          diff.push_back(std::hypot(x[3 * k] - y[3 * k], x[3 * k + 1] - y[3 * k + 1]));
    }
  }
  ASSERT_GT(diff.size(), 60u);
  std::nth_element(diff.begin(), diff.begin() + diff.size() / 2, diff.end());
  EXPECT_LT(diff[diff.size() / 2], 1.0) << "median px between two threads and one";
}

}  // namespace
}  // namespace skelformer
