// OpenPose-style JSON folders and the 2D npz written from detections.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/io/openpose_json_writer.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

MultiViewKeypoints2D sample() {
  MultiViewKeypoints2D kp;
  kp.resize(2, 3, 1, 65);
  kp.layout = "wholebody65";
  kp.fps = 60;
  kp.camera_names = {"cam01", "cam02"};
  const auto& wb = get_layout("wholebody65");
  for (int64_t c = 0; c < 2; ++c)
    for (int64_t f = 0; f < 3; ++f) {
      if (c == 1 && f == 2) continue;  // no person there
      kp.person_id(c, f, 0) = 0;
      for (int k = 0; k < 65; ++k) {
        if (wb.names[k] == "left_small_toe") continue;  // absent
        float* v = kp.at(c, f, 0, k);
        v[0] = 100.f + k + 10 * f, v[1] = 200.f + c, v[2] = 0.9f;
      }
    }
  return kp;
}

TEST(OpenPoseJsonWriter, FoldersFilesAndValues) {
  fs::path d = fs::temp_directory_path() / ("sf_openpose_writer_" + std::to_string(::getpid()));
  fs::remove_all(d);
  auto kp = sample();
  EXPECT_EQ(write_openpose_json_folders(kp, d.string()), 6);
  auto j = nlohmann::json::parse(read_file((d / "cam01_json" / "cam01_000000000001_keypoints.json").string()));
  ASSERT_EQ(j["people"].size(), 1u);
  auto pose = j["people"][0]["pose_keypoints_2d"].get<std::vector<double>>();
  ASSERT_EQ(pose.size(), 65u * 3);
  EXPECT_NEAR(pose[0], 100 + 10 - 0.5, 1e-4);  // OpenPose pixel convention
  EXPECT_NEAR(pose[1], 200 - 0.5, 1e-4);
  EXPECT_NEAR(pose[2], 0.9, 1e-6);
  int toe = get_layout("wholebody65").index("left_small_toe");
  EXPECT_EQ(pose[3 * toe + 2], 0.0);
  auto left = j["people"][0]["hand_left_keypoints_2d"].get<std::vector<double>>();
  ASSERT_EQ(left.size(), 21u * 3);
  EXPECT_NEAR(left[0], 100 + 23 + 10 - 0.5, 1e-4);  // left_hand_root is wholebody65 index 23
  EXPECT_EQ(j["people"][0]["hand_right_keypoints_2d"].size(), 63u);
  auto empty = nlohmann::json::parse(read_file((d / "cam02_json" / "cam02_000000000002_keypoints.json").string()));
  EXPECT_TRUE(empty["people"].empty());
  fs::remove_all(d);
}

TEST(OpenPoseJsonWriter, ARerunReplacesTheFoldersAsAWholeAndSweepsALeftoverPartial) {
  fs::path d = fs::temp_directory_path() / ("sf_openpose_rerun_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "cam01_json");
  fs::create_directories(d / "cam02_json.partial");
  write_file_atomic((d / "cam01_json" / "cam01_000000000099_keypoints.json").string(), "{}");  // an older, longer run
  write_file_atomic((d / "cam02_json.partial" / "stale.json").string(), "{}");                // an interrupted one
  EXPECT_EQ(write_openpose_json_folders(sample(), d.string()), 6);
  for (const char* cam : {"cam01", "cam02"}) {
    EXPECT_FALSE(fs::exists(d / (std::string(cam) + "_json.partial"))) << cam;
    int files = 0;
    for (const auto& e : fs::directory_iterator(d / (std::string(cam) + "_json"))) files += e.is_regular_file();
    EXPECT_EQ(files, 3) << cam;  // this run's frames only
  }
  EXPECT_FALSE(fs::exists(d / "cam01_json" / "cam01_000000000099_keypoints.json"));
  fs::remove_all(d);
}

TEST(OpenPoseJsonWriter, Npz) {
  fs::path p = fs::temp_directory_path() / ("sf_kp2d_" + std::to_string(::getpid()) + ".npz");
  auto kp = sample();
  write_keypoints2d_npz(p.string(), kp);
  Npz npz = read_npz(p.string());
  EXPECT_EQ(npz.at("keypoints2d").shape, (std::vector<int64_t>{2, 3, 1, 65, 3}));
  EXPECT_EQ(npz.at("layout").to_strings()[0], "wholebody65");
  EXPECT_EQ(npz.at("camera_names").to_strings(), (std::vector<std::string>{"cam01", "cam02"}));
  auto ids = npz.at("person_ids").to_ints();
  EXPECT_EQ(ids[5], -1);
  EXPECT_EQ(ids[0], 0);
  auto v = npz.at("keypoints2d").to_doubles();
  EXPECT_NEAR(v[0], 100, 1e-4);
  int toe = get_layout("wholebody65").index("left_small_toe");
  EXPECT_TRUE(std::isnan(v[3 * toe]));
  fs::remove(p);
}

}  // namespace
}  // namespace skelformer
