#include "skelformer/runtime/results_file.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"

namespace skelformer::runtime {
namespace {

// Every value finite (keypoint_error may be NaN: a frame with no visible keypoint).
template <class T>
void check_finite(const std::vector<T>& v, const char* name, const std::string& path) {
  for (const T& x : v) SF_THROW_IF(!std::isfinite(x), "{}: {} contains NaN or Inf", path, name);
}

void check(const SolveOutput& r, const std::string& path) {
  const size_t F = r.frames, J = r.joints, S = r.betas;
  SF_CHECK(r.poses.size() == F * J * 3 && r.trans.size() == F * 3 && r.shape.size() == S &&
           r.betas_per_frame.size() == F * S && r.joint_positions.size() == F * J * 3 && r.keypoint_error.size() == F);
  SF_THROW_IF(J != 52, "{}: the IK results npz holds SMPL+H poses (52 joints), got {}", path, J);
  check_finite(r.poses, "poses", path);
  check_finite(r.trans, "trans", path);
  check_finite(r.shape, "betas", path);
  check_finite(r.betas_per_frame, "betas_per_frame", path);
  check_finite(r.joint_positions, "joints", path);
}

}  // namespace

void write_results_npz(const std::string& path, const SolveOutput& r, double fps) {
  check(r, path);
  const int64_t F = r.frames, J = r.joints, S = r.betas;
  std::vector<double> trans(r.trans.begin(), r.trans.end());
  NpzWriter npz(path);
  npz.add_view("poses", r.poses, {F, J * 3});
  npz.add_view("trans", trans, {F, 3});
  npz.add_view("betas", r.shape, {S});
  npz.add("mocap_framerate", NpyArray::scalar_double(fps));
  npz.add("gender", NpyArray::scalar_string("neutral"));
  npz.add_view("betas_per_frame", r.betas_per_frame, {F, S});
  npz.add_view("joints", r.joint_positions, {F, J, 3});
  npz.add_view("keypoint_error", r.keypoint_error, {F});
  npz.commit();
}

void write_results_json(const std::string& path, const SolveOutput& r, double fps) {
  check(r, path);
  auto rows = [&](const auto& v, int64_t width) {
    nlohmann::json j = nlohmann::json::array();
    for (int64_t f = 0; f < r.frames; ++f)
      j.push_back(std::vector<double>(v.begin() + f * width, v.begin() + (f + 1) * width));
    return j;
  };
  nlohmann::json j;
  j["mocap_framerate"] = fps;
  j["gender"] = "neutral";
  j["frames"] = r.frames;
  j["poses"] = rows(r.poses, r.joints * 3);
  j["betas"] = r.shape;
  j["betas_per_frame"] = rows(r.betas_per_frame, r.betas);
  j["trans"] = rows(r.trans, 3);
  j["joints"] = rows(r.joint_positions, r.joints * 3);
  j["keypoint_error"] = std::vector<double>(r.keypoint_error.begin(), r.keypoint_error.end());  // NaN -> null
  write_file_atomic(path, j.dump() + "\n");
}

}  // namespace skelformer::runtime
