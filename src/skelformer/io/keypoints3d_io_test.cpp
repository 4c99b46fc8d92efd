#include "skelformer/io/keypoints3d_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

TEST(Keypoints3DIo, NpzRoundTripWithDiagnostics) {
  const fs::path dir = fs::temp_directory_path() / ("sf_kp3d_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Keypoints3D k;
  k.layout = "body25b";
  k.fps = 60;
  k.frames = 2;
  k.num_keypoints = 25;
  k.keypoints.assign(2 * 25 * 3, 0.25f);
  k.confidence.assign(2 * 25, 0.9f);
  k.confidence[7] = 0.f;
  k.keypoints[21] = k.keypoints[22] = k.keypoints[23] = NAN;
  k.reprojection_error.assign(50, 1.5f);
  k.views_used.assign(50, 0b1011);
  k.camera_names = {"a", "b", "c", "d"};
  const std::string p = (dir / "k.npz").string();
  write_keypoints3d_npz(p, k);
  const Npz raw = read_npz(p);
  EXPECT_EQ(raw.at("keypoints").shape, (std::vector<int64_t>{2, 25, 3}));
  EXPECT_EQ(raw.at("confidence").shape, (std::vector<int64_t>{2, 25}));
  EXPECT_EQ(raw.at("layout").to_strings()[0], "body25b");
  const Keypoints3D b = read_keypoints3d_npz(p);
  EXPECT_EQ(b.layout, "body25b");
  EXPECT_EQ(b.fps, 60);
  EXPECT_EQ(b.frames, 2);
  EXPECT_TRUE(std::isnan(b.keypoints[21]));
  EXPECT_EQ(b.views_used[3], 0b1011);
  EXPECT_EQ(b.camera_names, k.camera_names);
  // CSV
  const std::string csv = (dir / "k.csv").string();
  std::vector<std::string> names;
  for (int i = 0; i < 25; ++i) names.push_back("k" + std::to_string(i));
  write_keypoints3d_csv(csv, k, names);
  const std::string text = read_file(csv);
  EXPECT_EQ(text.rfind("frame,time,k0_x,k0_y,k0_z,k0_confidence", 0), 0u);
  EXPECT_NE(text.find(",,,,0"), std::string::npos);  // the missing keypoint
  fs::remove_all(dir);
}

TEST(Keypoints3DIo, ValidationNamesTheProblem) {
  Keypoints3D k;
  k.frames = 1;
  k.num_keypoints = 2;
  k.keypoints = {0, 0, 0, NAN, 0, 0};
  k.confidence = {1.f, 0.5f};  // NaN keypoint with confidence > 0
  try {
    k.validate("x.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("keypoint 1"), std::string::npos) << e.what();
  }
  k.keypoints[3] = 0;
  k.confidence[0] = 1.5f;
  EXPECT_THROW(k.validate("x.npz"), Error);
  k.confidence = {1.f};
  EXPECT_THROW(k.validate("x.npz"), Error);
  const fs::path p = fs::temp_directory_path() / ("sf_kp3d_bad_" + std::to_string(::getpid()) + ".npz");
  write_npz(p.string(), {{"keypoints", NpyArray::from_floats({0, 0, 0}, {1, 1, 3})}});
  try {
    read_keypoints3d_npz(p.string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("confidence"), std::string::npos) << e.what();
  }
  fs::remove(p);
}

TEST(Keypoints3DIo, ZeroFramesAndKeypointsNotMatchingTheLayoutAreRefused) {
  const fs::path p = fs::temp_directory_path() / ("sf_kp3d_layout_" + std::to_string(::getpid()) + ".npz");
  auto write_k = [&](int64_t F, int64_t K, const std::string& layout) {
    write_npz(p.string(), {{"keypoints", NpyArray::from_floats(std::vector<float>(F * K * 3, 0.f), {F, K, 3})},
                           {"confidence", NpyArray::from_floats(std::vector<float>(F * K, 1.f), {F, K})},
                           {"layout", NpyArray::scalar_string(layout)},
                           {"fps", NpyArray::scalar_double(30)}});
  };
  auto message = [&] {
    try {
      read_keypoints3d_npz(p.string());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  write_k(0, 25, "body25b");
  std::string m = message();
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("0 frames"), std::string::npos) << m;
  write_k(2, 17, "body25b");
  m = message();
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("'layout' 'body25b' has 25"), std::string::npos) << m;
  write_k(2, 17, "body99");
  m = message();
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("body99"), std::string::npos) << m;
  write_k(2, 17, "coco17");
  EXPECT_EQ(read_keypoints3d_npz(p.string()).frames, 2);
  fs::remove(p);
}

// A float64/int64 file (as NumPy writes by default) larger than the readers' chunks: every value is the double
// narrowed to float, every views_used the int64 narrowed.
TEST(Keypoints3DIo, Float64AndInt64ArraysAreNarrowedExactly) {
  const fs::path dir = fs::temp_directory_path() / ("sf_kp3d_f64_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const int64_t F = 700, K = 17;  // 11,900 views_used values: three of the reader's chunks
  std::vector<double> kp(static_cast<size_t>(F * K * 3)), conf(static_cast<size_t>(F * K)), err(conf.size());
  std::vector<int64_t> views(conf.size());
  for (size_t i = 0; i < kp.size(); ++i) kp[i] = std::sin(double(i)) * 1.2345678901234;
  for (size_t i = 0; i < conf.size(); ++i) {
    conf[i] = double(i % 10) / 9;
    err[i] = 1.0 / double(i + 1);
    views[i] = int64_t(i % 16);
  }
  const std::string p = (dir / "f64.npz").string();
  {
    NpzWriter w(p);
    w.add_view("keypoints", kp, {F, K, 3});
    w.add_view("confidence", conf, {F, K});
    w.add_view("reprojection_error", err, {F, K});
    w.add_view("views_used", views, {F, K});
    w.add("layout", NpyArray::scalar_string("coco17"));
    w.add("fps", NpyArray::scalar_double(50));
    w.commit();
  }
  const Keypoints3D k = read_keypoints3d_npz(p);
  ASSERT_EQ(k.keypoints.size(), kp.size());
  ASSERT_EQ(k.views_used.size(), views.size());
  for (size_t i = 0; i < kp.size(); ++i) ASSERT_EQ(k.keypoints[i], static_cast<float>(kp[i])) << i;
  for (size_t i = 0; i < conf.size(); ++i) {
    ASSERT_EQ(k.confidence[i], static_cast<float>(conf[i])) << i;
    ASSERT_EQ(k.reprojection_error[i], static_cast<float>(err[i])) << i;
    ASSERT_EQ(k.views_used[i], int32_t(views[i])) << i;
  }
  // Written back as float32 from the vectors themselves, and read again unchanged.
  write_keypoints3d_npz(p, k);
  const Keypoints3D b = read_keypoints3d_npz(p);
  EXPECT_TRUE(b.keypoints == k.keypoints);
  EXPECT_TRUE(b.views_used == k.views_used);
  EXPECT_EQ(read_npz(p).at("keypoints").dtype, DType::kFloat32);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skelformer
