#include "skelformer/io/keypoints3d_io.h"

#include <algorithm>
#include <sstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {
// Frees an array's bytes once converted; the key stays, so that errors still list what the file has.
void drop_bytes(NpyArray& a) { std::vector<uint8_t>().swap(a.bytes); }
}  // namespace

void write_keypoints3d_npz(const std::string& path, const Keypoints3D& k) {
  k.validate(path);
  NpzWriter npz(path);  // the arrays are deflated from k's own vectors, not copied first
  npz.add_view("keypoints", k.keypoints, {k.frames, k.num_keypoints, 3});
  npz.add_view("confidence", k.confidence, {k.frames, k.num_keypoints});
  npz.add("layout", NpyArray::scalar_string(k.layout));
  npz.add("fps", NpyArray::scalar_double(k.fps));
  if (!k.reprojection_error.empty()) npz.add_view("reprojection_error", k.reprojection_error, {k.frames, k.num_keypoints});
  if (!k.views_used.empty()) npz.add_view("views_used", k.views_used, {k.frames, k.num_keypoints});
  if (!k.camera_names.empty()) npz.add("camera_names", NpyArray::from_strings(k.camera_names));
  npz.commit();
}

Keypoints3D read_keypoints3d_npz(const std::string& path) {
  // Each array is narrowed straight into its vector (no float64 copy), and the file's copy of the large ones is
  // dropped once converted (docs/memory.md).
  Npz npz = read_npz(path);
  Keypoints3D k;
  const NpyArray& kp = npz_get(npz, "keypoints", path, "[F, K, 3] float, metres");
  SF_THROW_IF(kp.shape.size() != 3 || kp.shape[2] != 3 || !kp.is_numeric(),
              "{}: 'keypoints' has shape {}, expected [F, K, 3] numbers", path, kp.shape_str());
  k.frames = kp.shape[0];
  k.num_keypoints = kp.shape[1];
  SF_THROW_IF(k.frames < 1, "{}: 'keypoints' has shape {}: 0 frames, expected at least one frame", path,
              kp.shape_str());
  k.keypoints = kp.to_floats();
  drop_bytes(npz.at("keypoints"));
  const NpyArray& cf = npz_get(npz, "confidence", path, "[F, K] float in [0, 1]");
  SF_THROW_IF(cf.shape != std::vector<int64_t>({k.frames, k.num_keypoints}) || !cf.is_numeric(),
              "{}: 'confidence' has shape {}, expected [{}, {}] numbers", path, cf.shape_str(), k.frames,
              k.num_keypoints);
  k.confidence = cf.to_floats();
  drop_bytes(npz.at("confidence"));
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
    k.reprojection_error = it->second.to_floats();
    drop_bytes(it->second);
  }
  if (auto it = npz.find("views_used"); it != npz.end()) {
    const NpyArray& vu = it->second;
    SF_THROW_IF(!vu.is_numeric(), "{}: 'views_used' must be numeric", path);
    // Through int64 a chunk at a time (to_ints' checks), narrowed as before.
    const int64_t n = vu.numel(), chunk = 4096;
    k.views_used.resize(static_cast<size_t>(n));
    std::vector<int64_t> ints(static_cast<size_t>(std::min(n, chunk)));
    for (int64_t first = 0; first < n; first += chunk) {
      const int64_t m = std::min(chunk, n - first);
      vu.copy_to(ints.data(), first, m);
      for (int64_t i = 0; i < m; ++i) k.views_used[static_cast<size_t>(first + i)] = static_cast<int32_t>(ints[i]);
    }
    drop_bytes(it->second);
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
