#include "skelformer/io/calibration_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

class CalibrationIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sf_calib_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::string expect_error(const std::function<void()>& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    ADD_FAILURE() << "expected an Error";
    return "";
  }
  fs::path dir_;
};

const char* kToml = R"([cam_01]
name = "cam_01"
size = [ 1088.0, 1920.0]
matrix = [ [ 1681.2, 0.0, 532.9], [ 0.0, 1681.0, 948.1], [ 0.0, 0.0, 1.0]]
distortions = [ -0.0007, 0.0021, 9.5e-06, 1.07e-05]
rotation = [ 1.68, 1.04, -0.41]
translation = [ 0.32, 0.95, 2.89]
fisheye = false

[cam_02]
name = "cam_02"
size = [ 1088.0, 1920.0]
matrix = [ [ 1673.7, 0.0, 534.4], [ 0.0, 1673.7, 963.2], [ 0.0, 0.0, 1.0]]
distortions = [ -0.0007, 0.0021, 1.5e-05, 4.5e-06]
rotation = [ 1.34, 1.59, -1.19]
translation = [ -0.11, 0.77, 3.06]
fisheye = false

[metadata]
adjusted = false
error = 0.0
)";

TEST_F(CalibrationIo, ReadsPose2SimTomlWithPixelShiftAndRodrigues) {
  const auto cams = read_calibration(write("calib.toml", kToml));
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_EQ(cams[0].name, "cam_01");
  EXPECT_EQ(cams[0].width, 1088);
  EXPECT_EQ(cams[0].height, 1920);
  EXPECT_DOUBLE_EQ(cams[0].K(0, 0), 1681.2);
  EXPECT_DOUBLE_EQ(cams[0].K(0, 2), 532.9 + 0.5);  // OpenCV centre convention -> corner convention
  EXPECT_DOUBLE_EQ(cams[0].K(1, 2), 948.1 + 0.5);
  ASSERT_EQ(cams[0].dist.size(), 4u);
  EXPECT_DOUBLE_EQ(cams[0].dist[2], 9.5e-06);
  EXPECT_NEAR((cams[0].R - rodrigues_to_matrix(Eigen::Vector3d(1.68, 1.04, -0.41))).norm(), 0, 1e-15);
  EXPECT_DOUBLE_EQ(cams[1].t.x(), -0.11);
  EXPECT_FALSE(cams[1].fisheye);
}

TEST_F(CalibrationIo, TomlRoundTrip) {
  const auto cams = read_calibration(write("calib.toml", kToml));
  const std::string out = (dir_ / "out.toml").string();
  write_calibration_toml(out, cams);
  const auto back = read_calibration(out);
  ASSERT_EQ(back.size(), cams.size());
  for (size_t i = 0; i < cams.size(); ++i) {
    EXPECT_EQ(back[i].name, cams[i].name);
    EXPECT_NEAR((back[i].K - cams[i].K).norm(), 0, 1e-9);
    EXPECT_NEAR((back[i].R - cams[i].R).norm(), 0, 1e-12);
    EXPECT_NEAR((back[i].t - cams[i].t).norm(), 0, 1e-12);
    EXPECT_EQ(back[i].dist, cams[i].dist);
  }
}

TEST_F(CalibrationIo, FreeMoCapMillimetresDetectedOrForced) {
  std::string mm = kToml;
  mm.replace(mm.find("[ 0.32, 0.95, 2.89]"), 19, "[ 320.0, 950.0, 2890.0]");
  mm.replace(mm.find("[ -0.11, 0.77, 3.06]"), 20, "[ -110.0, 770.0, 3060.0]");
  const std::string p = write("freemocap.toml", mm);
  const auto cams = read_calibration(p);
  EXPECT_NEAR(cams[0].t.z(), 2.89, 1e-12);
  CalibrationReadOptions o;
  o.units = "m";
  EXPECT_NEAR(read_calibration(p, o)[0].t.z(), 2890.0, 1e-9);
  o.units = "mm";
  EXPECT_NEAR(read_calibration(write("m.toml", kToml), o)[0].t.z(), 0.00289, 1e-12);
  o.units = "inches";
  EXPECT_THROW(read_calibration(p, o), Error);
}

TEST_F(CalibrationIo, TomlErrorsNameFileCameraAndField) {
  std::string bad = kToml;
  bad.replace(bad.find("rotation = [ 1.34, 1.59, -1.19]"), 31, "rotation = [ 1.34, 1.59]");
  std::string msg = expect_error([&] { read_calibration(write("bad.toml", bad)); });
  EXPECT_NE(msg.find("bad.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cam_02"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rotation"), std::string::npos) << msg;
  std::string missing = kToml;
  missing.replace(missing.find("translation = [ 0.32, 0.95, 2.89]"), 33, "");
  msg = expect_error([&] { read_calibration(write("missing.toml", missing)); });
  EXPECT_NE(msg.find("translation"), std::string::npos) << msg;
  msg = expect_error([&] { read_calibration(write("trunc.toml", std::string(kToml).substr(0, 120))); });
  EXPECT_NE(msg.find("trunc.toml"), std::string::npos) << msg;
  EXPECT_THROW(read_calibration((dir_ / "absent.toml").string()), Error);
  EXPECT_THROW(read_calibration(write("calib.txt", "x")), Error);
  EXPECT_THROW(read_calibration(write("empty.toml", "[metadata]\nerror = 0.0\n")), Error);
  std::string nan = kToml;
  nan.replace(nan.find("translation = [ 0.32, 0.95, 2.89]"), 33, "translation = [ 0.32, nan, 2.89]");
  msg = expect_error([&] { read_calibration(write("nan.toml", nan)); });
  EXPECT_NE(msg.find("nan.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("translation"), std::string::npos) << msg;
}

TEST_F(CalibrationIo, ReadsEasyMocapIntriExtri) {
  write("intri.yml", R"(%YAML:1.0
---
names:
   - "01"
   - "02"
K_01: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1000., 0., 500., 0., 1010., 400., 0., 0., 1. ]
dist_01: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.01, 0., 0., 0. ]
K_02: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 900., 0., 480., 0., 900., 360., 0., 0., 1. ]
dist_02: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
)");
  write("extri.yml", R"(%YAML:1.0
---
names:
   - "01"
   - "02"
R_01: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.1, 0.2, 0.3 ]
T_01: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.5, -0.2, 3.0 ]
Rot_02: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T_02: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 4.0 ]
)");
  for (const std::string& p : {dir_.string(), (dir_ / "intri.yml").string(), (dir_ / "extri.yml").string()}) {
    const auto cams = read_calibration(p);
    ASSERT_EQ(cams.size(), 2u);
    EXPECT_EQ(cams[0].name, "01");
    EXPECT_DOUBLE_EQ(cams[0].K(1, 1), 1010.);
    EXPECT_DOUBLE_EQ(cams[0].K(0, 2), 500.5);
    EXPECT_EQ(cams[0].dist.size(), 5u);
    EXPECT_NEAR((cams[0].R - rodrigues_to_matrix(Eigen::Vector3d(0.1, 0.2, 0.3))).norm(), 0, 1e-12);
    EXPECT_DOUBLE_EQ(cams[1].t.z(), 4.0);
  }
  write("extri.yml", "%YAML:1.0\n---\nnames:\n   - \"01\"\n");
  const std::string msg = expect_error([&] { read_calibration(dir_.string()); });
  EXPECT_NE(msg.find("extri.yml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'01'"), std::string::npos) << msg;
}

TEST_F(CalibrationIo, ReadsOpenCvYamlAndXml) {
  const std::string yml = write("cam_left.yml", R"(%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600., 0., 320., 0., 600., 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.05, 0., 0., 0. ]
rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0.5, 0. ]
tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.1, 0., 2. ]
)");
  auto cams = read_calibration(yml);
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].name, "cam_left");
  EXPECT_EQ(cams[0].width, 640);
  EXPECT_DOUBLE_EQ(cams[0].K(1, 2), 240.5);
  EXPECT_NEAR((cams[0].R - rodrigues_to_matrix(Eigen::Vector3d(0, 0.5, 0))).norm(), 0, 1e-12);
  const std::string xml = write("cam.xml", R"(<?xml version="1.0"?>
<opencv_storage>
<image_width>800</image_width>
<image_height>600</image_height>
<camera_matrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt>
  <data>700. 0. 400. 0. 700. 300. 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt>
  <data>0. 0. 0. 0.</data></distortion_coefficients>
</opencv_storage>
)");
  cams = read_calibration(xml);
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_DOUBLE_EQ(cams[0].K(0, 0), 700.);
  EXPECT_EQ(cams[0].height, 600);
  EXPECT_THROW(read_calibration(write("bad.yml", "%YAML:1.0\n---\nfoo: [1, 2\n")), Error);
  const std::string msg = expect_error([&] { read_calibration(write("nok.yml", "%YAML:1.0\n---\nimage_width: 3\n")); });
  EXPECT_NE(msg.find("K"), std::string::npos) << msg;
}

TEST_F(CalibrationIo, ReadsJsonForms) {
  const std::string list = write("cams.json", R"({"units": "m", "cameras": [
    {"name": "a", "size": [640, 480], "matrix": [[600, 0, 320], [0, 600, 240], [0, 0, 1]],
     "distortions": [0.01, 0, 0, 0], "rotation": [0, 0, 0.1], "translation": [0, 0, 2]},
    {"name": "b", "matrix": [[600, 0, 320], [0, 600, 240], [0, 0, 1]],
     "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "translation": [1, 0, 2], "fisheye": true}]})");
  auto cams = read_calibration(list);
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_EQ(cams[1].name, "b");
  EXPECT_TRUE(cams[1].fisheye);
  EXPECT_NEAR((cams[0].R - rodrigues_to_matrix(Eigen::Vector3d(0, 0, 0.1))).norm(), 0, 1e-12);
  const std::string keyed = write("keyed.json", R"({"cam_1": {"matrix": [[600, 0, 320], [0, 600, 240], [0, 0, 1]],
    "rotation": [0, 0, 0], "translation": [0, 0, 2000]}})");
  cams = read_calibration(keyed);
  EXPECT_EQ(cams[0].name, "cam_1");
  EXPECT_NEAR(cams[0].t.z(), 2.0, 1e-12);  // millimetres detected
  std::string msg = expect_error([&] { read_calibration(write("t.json", R"({"cameras": [{"name": "x", "matrix": [[1)")); });
  EXPECT_NE(msg.find("t.json"), std::string::npos);
  msg = expect_error([&] {
    read_calibration(write("m.json", R"({"cameras": [{"name": "x", "matrix": [[600, 0, 320], [0, 600, 240], [0, 0, 1]],
      "translation": [0, 0, 2]}]})"));
  });
  EXPECT_NE(msg.find("'x'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rotation"), std::string::npos) << msg;
}

}  // namespace
}  // namespace skelformer
