#include "skelformer/io/keypoints3d_io.h"

#include <sstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

void write_keypoints3d_npz(const std::string& path, const Keypoints3D& k) {
  k.validate(path);
  Npz npz;
  npz["keypoints"] = NpyArray::from_floats(k.keypoints, {k.frames, k.num_keypoints, 3});
  npz["confidence"] = NpyArray::from_floats(k.confidence, {k.frames, k.num_keypoints});
  npz["layout"] = NpyArray::scalar_string(k.layout);
  npz["fps"] = NpyArray::scalar_double(k.fps);
  if (!k.reprojection_error.empty())
    npz["reprojection_error"] = NpyArray::from_floats(k.reprojection_error, {k.frames, k.num_keypoints});
  if (!k.views_used.empty()) npz["views_used"] = NpyArray::from_int32s(k.views_used, {k.frames, k.num_keypoints});
  if (!k.camera_names.empty()) npz["camera_names"] = NpyArray::from_strings(k.camera_names);
  write_npz(path, npz);
}

Keypoints3D read_keypoints3d_npz(const std::string& path) {
  const Npz npz = read_npz(path);
  Keypoints3D k;
  const NpyArray& kp = npz_get(npz, "keypoints", path, "[F, K, 3] float, metres");
  SF_THROW_IF(kp.shape.size() != 3 || kp.shape[2] != 3 || !kp.is_numeric(),
              "{}: 'keypoints' has shape {}, expected [F, K, 3] numbers", path, kp.shape_str());
  k.frames = kp.shape[0];
  k.num_keypoints = kp.shape[1];
  SF_THROW_IF(k.frames < 1, "{}: 'keypoints' has shape {}: 0 frames, expected at least one frame", path,
              kp.shape_str());
  for (double v : kp.to_doubles()) k.keypoints.push_back(static_cast<float>(v));
  const NpyArray& cf = npz_get(npz, "confidence", path, "[F, K] float in [0, 1]");
  SF_THROW_IF(cf.shape != std::vector<int64_t>({k.frames, k.num_keypoints}) || !cf.is_numeric(),
              "{}: 'confidence' has shape {}, expected [{}, {}] numbers", path, cf.shape_str(), k.frames,
              k.num_keypoints);
  for (double v : cf.to_doubles()) k.confidence.push_back(static_cast<float>(v));
  const NpyArray& ly = npz_get(npz, "layout", path, "0-d string");
  SF_THROW_IF(!ly.is_string() || ly.numel() != 1, "{}: 'layout' must be one string", path);
  k.layout = ly.to_strings()[0];
  int expected_k = 0;
  try {
    expected_k = get_layout(k.layout).size();
  } catch (const Error& e) {
    SF_THROW("{}: 'layout': {}", path, e.what());
  }
  SF_THROW_IF(k.num_keypoints != expected_k,
              "{}: 'keypoints' has {} keypoints per frame but 'layout' '{}' has {}", path, k.num_keypoints,
              k.layout, expected_k);
  const NpyArray& fp = npz_get(npz, "fps", path, "0-d float");
  SF_THROW_IF(!fp.is_numeric() || fp.numel() != 1, "{}: 'fps' must be one number", path);
  k.fps = fp.to_doubles()[0];
  if (auto it = npz.find("reprojection_error"); it != npz.end()) {
    SF_THROW_IF(!it->second.is_numeric(), "{}: 'reprojection_error' must be numeric", path);
    for (double v : it->second.to_doubles()) k.reprojection_error.push_back(static_cast<float>(v));
  }
  if (auto it = npz.find("views_used"); it != npz.end()) {
    SF_THROW_IF(!it->second.is_numeric(), "{}: 'views_used' must be numeric", path);
    for (int64_t v : it->second.to_ints()) k.views_used.push_back(static_cast<int32_t>(v));
  }
  if (auto it = npz.find("camera_names"); it != npz.end()) {
    SF_THROW_IF(!it->second.is_string(), "{}: 'camera_names' must be strings", path);
    k.camera_names = it->second.to_strings();
  }
  k.validate(path);
  return k;
}



void write_keypoints3d_csv(const std::string& path, const Keypoints3D& k, const std::vector<std::string>& names) {
  k.validate(path);
  SF_THROW_IF(static_cast<int64_t>(names.size()) != k.num_keypoints, "{}: {} keypoint names for {} keypoints", path,
              names.size(), k.num_keypoints);
  std::ostringstream o;
  o << "frame,time";
  for (const auto& n : names) o << "," << n << "_x," << n << "_y," << n << "_z," << n << "_confidence";
  o << "\n";
  const double fps = k.fps > 0 ? k.fps : 1.0;
  for (int64_t f = 0; f < k.frames; ++f) {
    o << f << "," << fmt::format("{}", f / fps);
    for (int64_t j = 0; j < k.num_keypoints; ++j) {
      const size_t i = static_cast<size_t>(f * k.num_keypoints + j);
      if (k.confidence[i] > 0)
        o << fmt::format(",{},{},{},{}", k.keypoints[3 * i], k.keypoints[3 * i + 1], k.keypoints[3 * i + 2], k.confidence[i]);
      else
        o << ",,,,0";
    }
    o << "\n";
  }
  write_file_atomic(path, o.str());
}

}  // namespace skelformer
