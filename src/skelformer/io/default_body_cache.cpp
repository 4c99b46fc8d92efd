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

#ifndef SF_DEFAULT_BODY_KEY
#error "SF_DEFAULT_BODY_KEY (the hash of the default body generator's sources) is set by src/skelformer/io/CMakeLists.txt"
#endif

namespace skelformer {
namespace {
namespace fs = std::filesystem;

constexpr int kFormat = 1;  // bump when the layout below changes
const char* kReg = "kpreg_";
const char* kNames = "kpnames_";

at::Tensor array(const Npz& z, const std::string& key, const std::string& path, at::ScalarType type) {
  return npy_to_tensor(npz_get(z, key, path, "(a default body cache member)"), path + ":" + key, type);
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

std::string default_body_cache_path() {
  std::string dir;
  if (const char* c = std::getenv("SKELFORMER_CACHE"); c && *c) {
    if (std::strcmp(c, "off") == 0) return "";
    dir = c;
  } else if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    dir = std::string(x) + "/skelformer";
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    dir = std::string(h) + "/.cache/skelformer";
  } else {
    return "";
  }
  return fmt::format("{}/default_body-{}-v{}.npz", dir, SF_DEFAULT_BODY_KEY, kFormat);
}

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
  const Npz z = read_npz(path);
  BodyModel m;
  auto str = [&](const std::string& key) {
    const auto& a = npz_get(z, key, path, "a string");
    SF_THROW_IF(!a.is_string() || a.numel() != 1, "{}: '{}' must be one string", path, key);
    return a.to_strings()[0];
  };
  m.name = str("name");
  m.gender = str("gender");
  const std::string family = str("family");
  SF_THROW_IF(family != family_name(BodyFamily::kSMPLH), "{}: family '{}', expected smplh", path, family);
  m.family = BodyFamily::kSMPLH;
  m.v_template = array(z, "v_template", path, at::kFloat);
  m.shapedirs = array(z, "shapedirs", path, at::kFloat);
  m.J_regressor = array(z, "J_regressor", path, at::kFloat);
  m.weights = array(z, "weights", path, at::kFloat);
  m.faces = array(z, "faces", path, at::kLong);
  m.parents = npz_get(z, "parents", path, "[J] integers").to_ints();
  const auto cols = npz_get(z, "posedirs_columns", path, "[1] integer").to_ints();
  SF_THROW_IF(cols.size() != 1 || cols[0] < 0, "{}: posedirs_columns must be one count >= 0", path);
  m.posedirs = lazily_zeroed({m.v_template.size(0), 3, cols[0]});
  for (const auto& [key, a] : z) {
    if (key.rfind(kReg, 0) != 0) continue;
    const std::string layout = key.substr(std::strlen(kReg));
    KeypointRegressor r;
    r.matrix = array(z, key, path, at::kFloat);
    const auto& names = npz_get(z, kNames + layout, path, "strings");
    SF_THROW_IF(!names.is_string(), "{}: '{}{}' must hold strings", path, kNames, layout);
    r.names = names.to_strings();
    m.keypoint_regressors[layout] = std::move(r);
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
