// OpenPose-style JSON folders and the 2D-keypoint npz (openpose_json_writer.h).
#include "skelformer/io/openpose_json_writer.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

namespace {

// [x, y, c] * count for keypoints idx (-1 = absent), OpenPose convention.
nlohmann::json flat(const MultiViewKeypoints2D& kp, int64_t c, int64_t f, int64_t p, const std::vector<int>& idx) {
  nlohmann::json a = nlohmann::json::array();
  for (int k : idx) {
    const float* v = k >= 0 ? kp.at(c, f, p, k) : nullptr;
    if (!v || !(v[2] > 0) || !std::isfinite(v[0]) || !std::isfinite(v[1])) {
      a.push_back(0.0), a.push_back(0.0), a.push_back(0.0);
    } else {
      a.push_back(v[0] - 0.5), a.push_back(v[1] - 0.5), a.push_back(v[2]);
    }
  }
  return a;
}

// Indices of the 21 points of one hand in `layout`, empty unless all are there.
std::vector<int> hand_indices(const KeypointLayout& layout, const std::string& side) {
  std::vector<int> m = layout_mapping(layout, sided_hand_layout(side));
  for (int k : m)
    if (k < 0) return {};
  return m;
}

}  // namespace

int64_t write_openpose_json_folders(const MultiViewKeypoints2D& kp, const std::string& out_dir) {
  kp.validate("write_openpose_json_folders");
  const KeypointLayout& layout = get_layout(kp.layout);
  std::vector<int> all(kp.num_keypoints);
  for (int k = 0; k < kp.num_keypoints; ++k) all[k] = k;
  std::vector<int> left = hand_indices(layout, "left"), right = hand_indices(layout, "right");
  int64_t written = 0;
  for (int64_t c = 0; c < kp.cameras(); ++c) {
    const std::string& cam = kp.camera_names[c];
    SF_THROW_IF(cam.empty(), "write_openpose_json_folders: camera {} has no name", c);
    // The folder is written as <camera>_json.partial and renamed when complete, so a run that stops part-way
    // leaves a folder that says so, never a <camera>_json that lacks frames (docs/reliability.md).
    const std::filesystem::path final_dir = std::filesystem::path(out_dir) / (cam + "_json");
    const std::filesystem::path dir = std::filesystem::path(out_dir) / (cam + "_json.partial");
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);  // an earlier run's leftover
    SF_THROW_IF(ec, "{}: cannot remove the leftover folder of an earlier run ({})", dir.string(), ec.message());
    std::filesystem::create_directories(dir, ec);
    SF_THROW_IF(ec, "{}: cannot create directory ({})", dir.string(), ec.message());
    for (int64_t f = 0; f < kp.frames; ++f) {
      nlohmann::json people = nlohmann::json::array();
      for (int64_t p = 0; p < kp.persons; ++p) {
        if (!kp.person_present(c, f, p)) continue;
        nlohmann::json person = {{"person_id", {kp.person_id(c, f, p)}},
                                 {"pose_keypoints_2d", flat(kp, c, f, p, all)},
                                 {"face_keypoints_2d", nlohmann::json::array()},
                                 {"hand_left_keypoints_2d", flat(kp, c, f, p, left)},
                                 {"hand_right_keypoints_2d", flat(kp, c, f, p, right)},
                                 {"pose_keypoints_3d", nlohmann::json::array()},
                                 {"face_keypoints_3d", nlohmann::json::array()},
                                 {"hand_left_keypoints_3d", nlohmann::json::array()},
                                 {"hand_right_keypoints_3d", nlohmann::json::array()}};
        people.push_back(person);
      }
      nlohmann::json doc = {{"version", 1.3}, {"people", people}};
      std::string name = fmt::format("{}_{:012d}_keypoints.json", cam, f);
      write_file_atomic((dir / name).string(), doc.dump());
      ++written;
    }
    std::filesystem::remove_all(final_dir, ec);  // the folder of an earlier run, replaced as a whole
    SF_THROW_IF(ec, "{}: cannot replace the folder ({})", final_dir.string(), ec.message());
    std::filesystem::rename(dir, final_dir, ec);
    SF_THROW_IF(ec, "{}: cannot rename to {} ({})", dir.string(), final_dir.string(), ec.message());
  }
  return written;
}

}  // namespace skelformer
