#include "skelformer/runtime/weights_file.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"

namespace skelformer {
namespace {

constexpr const char* kFormat = "skelformer-ik-weights-2";
constexpr const char* kModelPrefix = "model/";

std::string npz_string(const Npz& npz, const std::string& key, const std::string& path) {
  const NpyArray& a = npz_get(npz, key, path, "a 0-d string");
  SF_THROW_IF(!a.is_string() || a.numel() != 1, "{}: '{}' is {} {}, expected a 0-d string", path, key,
              dtype_name(a.dtype, a.itemsize), a.shape_str());
  return a.to_strings()[0];
}

// Checks that parents [J] holds a kinematic tree (every parent precedes its joint).
void check_parents(const std::vector<int64_t>& parents, const std::string& path) {
  for (size_t j = 0; j < parents.size(); ++j)
    SF_THROW_IF(parents[j] < -1 || parents[j] >= static_cast<int64_t>(j),
                "{}: parents[{}] = {}, expected -1 (a root) or a joint that precedes it", path, j, parents[j]);
}

}  // namespace

bool is_libtorch_archive(const std::string& path) {
  // The first local header: signature, ..., name length at 26, the name at 30. An npz's members are "<key>.npy".
  std::ifstream f(path, std::ios::binary);
  char h[30];
  if (!f.read(h, 30) || std::memcmp(h, "PK\x03\x04", 4) != 0) return false;
  const size_t n = static_cast<uint8_t>(h[26]) | (static_cast<uint8_t>(h[27]) << 8);
  std::string name(n, '\0');
  if (!f.read(name.data(), static_cast<std::streamsize>(n))) return false;
  return !(n > 4 && name.compare(n - 4, 4, ".npy") == 0);
}

WeightsFile read_weights_file(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "weights file '{}' does not exist", path);
  SF_THROW_IF(is_libtorch_archive(path),
              "{}: a LibTorch archive, not an npz (weights format 1 of SkelFormer-C++ before 2026-12-18 was one); "
              "convert a file you made once with `skelformer data upgrade-weights {} --out NEW.npz`",
              path, path);
  Npz npz = read_npz(path);
  SF_THROW_IF(!npz.count("format"), "{}: not a SkelFormer weights file (no 'format' array; expected '{}')", path,
              kFormat);
  const std::string format = npz_string(npz, "format", path);
  SF_THROW_IF(format != kFormat, "{}: not a SkelFormer weights file (format '{}', expected '{}')", path, format,
              kFormat);
  WeightsFile w;
  WeightsMeta& meta = w.meta;
  meta.options = SkelFormerOptions::from_json(npz_string(npz, "options", path), path + ":options");
  meta.layout = npz_string(npz, "layout", path);
  meta.body_name = npz_string(npz, "body_name", path);
  meta.body_fingerprint = npz_string(npz, "body_fingerprint", path);
  meta.info = npz_string(npz, "info", path);
  const int64_t J = meta.options.num_joints;
  const NpyArray& parents = npz_get(npz, "parents", path, fmt::format("[num_joints={}] int64", J));
  SF_THROW_IF(parents.dtype != DType::kInt64 || parents.shape != std::vector<int64_t>{J},
              "{}: 'parents' is {} {}, expected [num_joints={}] int64", path, dtype_name(parents.dtype, parents.itemsize),
              parents.shape_str(), J);
  meta.parents = parents.to_ints();
  check_parents(meta.parents, path);
  const size_t prefix = std::strlen(kModelPrefix);
  for (auto& [key, a] : npz) {
    if (key.compare(0, prefix, kModelPrefix) != 0) continue;
    const std::string what = path + ":" + key;
    SF_THROW_IF(a.dtype != DType::kFloat32, "{}: {} {}, expected float32", what, dtype_name(a.dtype, a.itemsize),
                a.shape_str());
    const auto* v = reinterpret_cast<const float*>(a.bytes.data());
    for (int64_t i = 0; i < a.numel(); ++i) SF_THROW_IF(!std::isfinite(v[i]), "{}: holds NaN or Inf", what);
    w.arrays.emplace(key.substr(prefix), std::move(a));
  }
  return w;
}

std::string body_fingerprint(int64_t J, int64_t V, int64_t S, const std::vector<int64_t>& parents,
                             const std::vector<double>& rest) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a over the bytes of each int64
  auto mix = [&](int64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= static_cast<uint64_t>(v >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  mix(J), mix(V), mix(S);
  for (auto p : parents) mix(p);
  for (double x : rest) mix(static_cast<int64_t>(std::llround(x * 1e4)));
  std::ostringstream s;
  s << std::hex << h;
  return s.str();
}

std::string body_fingerprint(const BodyArrays& b) {
  std::vector<double> rest(static_cast<size_t>(b.J) * 3, 0.0);  // [J, 3] = J_regressor @ v_template
  for (int64_t j = 0; j < b.J; ++j)
    for (int64_t v = 0; v < b.V; ++v) {
      const double w = b.J_regressor[j * b.V + v];
      if (w == 0) continue;
      for (int c = 0; c < 3; ++c) rest[j * 3 + c] += w * b.v_template[v * 3 + c];
    }
  // The rest joints in float32, as the LibTorch path computes them, so both paths give the same digest.
  for (double& x : rest) x = static_cast<float>(x);
  return body_fingerprint(b.J, b.V, b.S, b.parents, rest);
}

void check_weights_compatible(const WeightsMeta& meta, const BodyArrays& body, const std::string& wpath) {
  SF_THROW_IF(body.J != meta.options.num_joints, "weights '{}' predict {} joints but body '{}' has {}", wpath,
              meta.options.num_joints, body.name, body.J);
  SF_THROW_IF(body.parents != meta.parents, "weights '{}' were trained for a different kinematic tree than body '{}'",
              wpath, body.name);
  SF_THROW_IF(body.S < meta.options.num_betas,
              "weights '{}' predict {} betas but body '{}' has only {} shape components", wpath,
              meta.options.num_betas, body.name, body.S);
  const auto reg = body.keypoint_regressors.find(meta.layout);
  SF_THROW_IF(reg == body.keypoint_regressors.end(),
              "weights '{}' take '{}' keypoints but body '{}' has no keypoint regressor for that layout", wpath,
              meta.layout, body.name);
  SF_THROW_IF(static_cast<int64_t>(reg->second.names.size()) != meta.options.num_keypoints,
              "weights '{}' take {} keypoints but body '{}' regresses {} for '{}'", wpath, meta.options.num_keypoints,
              body.name, reg->second.names.size(), meta.layout);
  if (body_fingerprint(body) != meta.body_fingerprint)
    log_warn(fmt::format("weights '{}' were trained on body '{}' ({}); body '{}' has the same skeleton but a "
                         "different rest shape: results will be less accurate",
                         wpath, meta.body_name, meta.body_fingerprint, body.name));
}

std::string resolve_weights_path(const std::string& explicit_path, const std::string& source_dir) {
  if (!explicit_path.empty()) {
    SF_THROW_IF(!path_exists(explicit_path), "weights file '{}' (--weights) does not exist", explicit_path);
    return explicit_path;
  }
  if (const char* env = std::getenv("SKELFORMER_WEIGHTS"); env && *env) {
    SF_THROW_IF(!path_exists(env), "weights file '{}' ($SKELFORMER_WEIGHTS) does not exist", env);
    return env;
  }
  std::string p = source_dir + "/weights/" + kDefaultWeightsFile;
  SF_THROW_IF(!path_exists(p),
              "no SkelFormer weights: give --weights FILE or set $SKELFORMER_WEIGHTS (the shipped file {} is "
              "missing)",
              p);
  return p;
}

}  // namespace skelformer
