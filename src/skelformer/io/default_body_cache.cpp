#include "skelformer/io/default_body_cache.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "skelformer/body/default_body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {
namespace fs = std::filesystem;

const char* kReg = "kpreg_";
const char* kNames = "kpnames_";

// A float32 / int64 tensor that takes over the vector's memory (no copy).
template <class T>
at::Tensor take(std::vector<T>&& v, std::vector<int64_t> sizes, at::ScalarType type) {
  auto* owner = new std::vector<T>(std::move(v));
  return torch::from_blob(owner->data(), sizes, [owner](void*) { delete owner; }, torch::TensorOptions().dtype(type));
}

// A float32 tensor of zeros whose memory comes from calloc: for a block this large glibc maps fresh pages and
// skips the memset, so the pages cost nothing until touched (and reading untouched pages maps the kernel's
// one zero page). The default body's pose correctives are 38 MB of zeros; filling them was a quarter of
// `solve`'s start-up.
at::Tensor lazily_zeroed(at::IntArrayRef sizes) {
  int64_t n = 1;
  for (auto s : sizes) n *= s;
  void* p = std::calloc(static_cast<size_t>(std::max<int64_t>(n, 1)), sizeof(float));
  SF_THROW_IF(p == nullptr, "default body cache: out of memory for {} floats of pose correctives", n);
  return torch::from_blob(p, sizes, [](void* q) { std::free(q); }, torch::TensorOptions().dtype(torch::kFloat));
}

}  // namespace

void write_default_body_cache(const BodyModel& m, const std::string& path) {
  m.validate("default body cache " + path);
  SF_THROW_IF(m.has_pose_correctives(),
              "default body cache {}: the body has pose correctives, which this format does not store", path);
  Npz z;
  auto f32 = [](const at::Tensor& t) { return tensor_to_npy(t.to(at::kCPU, at::kFloat).contiguous()); };
  z["v_template"] = f32(m.v_template);
  z["shapedirs"] = f32(m.shapedirs);
  z["J_regressor"] = f32(m.J_regressor);
  z["weights"] = f32(m.weights);
  z["faces"] = tensor_to_npy(m.faces.to(at::kCPU, at::kLong).contiguous());
  z["parents"] = NpyArray::from_ints(m.parents, {static_cast<int64_t>(m.parents.size())});
  z["posedirs_columns"] = NpyArray::from_ints({m.posedirs.size(2)}, {1});
  z["name"] = NpyArray::scalar_string(m.name);
  z["gender"] = NpyArray::scalar_string(m.gender);
  z["family"] = NpyArray::scalar_string(family_name(m.family));
  for (const auto& [layout, r] : m.keypoint_regressors) {
    z[kReg + layout] = f32(r.matrix);
    z[kNames + layout] = NpyArray::from_strings(r.names);
  }
  fs::create_directories(fs::path(path).parent_path());
  write_npz(path, z, /*compress=*/false);  // stored: reading is a copy, not an inflate
}

BodyModel read_default_body_cache(const std::string& path) {
  BodyArrays b = read_default_body_cache_arrays(path);  // the one reader of the format (body_arrays.h)
  BodyModel m;
  m.name = b.name;
  m.gender = b.gender;
  m.family = BodyFamily::kSMPLH;
  m.v_template = take(std::move(b.v_template), {b.V, 3}, torch::kFloat);
  m.shapedirs = take(std::move(b.shapedirs), {b.V, 3, b.S}, torch::kFloat);
  m.J_regressor = take(std::move(b.J_regressor), {b.J, b.V}, torch::kFloat);
  m.weights = take(std::move(b.weights), {b.V, b.J}, torch::kFloat);
  const int64_t F = static_cast<int64_t>(b.faces.size()) / 3;
  m.faces = take(std::move(b.faces), {F, 3}, torch::kLong);
  m.parents = b.parents;
  m.posedirs = lazily_zeroed({b.V, 3, b.P});
  for (auto& [layout, r] : b.keypoint_regressors) {
    KeypointRegressor k;
    const int64_t K = static_cast<int64_t>(r.names.size());
    k.matrix = take(std::move(r.matrix), {K, b.V}, torch::kFloat);
    k.names = std::move(r.names);
    m.keypoint_regressors[layout] = std::move(k);
  }
  m.validate(path);
  return m;
}

BodyModel load_default_body_cached() {
  const std::string path = default_body_cache_path();
  if (!path.empty() && path_exists(path)) {
    try {
      return read_default_body_cache(path);
    } catch (const std::exception& e) {
      log_warn(fmt::format("default body cache: {}; generating the body again", e.what()));
    }
  }
  BodyModel m = make_default_body();
  if (!path.empty()) {
    try {
      write_default_body_cache(m, path);
      log_info(fmt::format("default body generated and cached in {}", path));
    } catch (const std::exception& e) {
      log_warn(fmt::format("default body cache: could not write {}: {}", path, e.what()));
    }
  }
  return m;
}

}  // namespace skelformer
