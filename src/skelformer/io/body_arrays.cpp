#include "skelformer/io/body_arrays.h"

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"

#ifndef SF_DEFAULT_BODY_KEY
#error "SF_DEFAULT_BODY_KEY (the hash of the default body generator's sources) is set by src/skelformer/io/CMakeLists.txt"
#endif

namespace skelformer {
namespace {

constexpr int kFormat = 1;  // the cache file's layout (default_body_cache.h); bump when it changes (apps/cli/CMakeLists.txt
                            // names the build's copy of the body with it too)
const char* kReg = "kpreg_";
const char* kNames = "kpnames_";

// `key` as float32 values of the given shape ("V" etc. in `expected` for the message).
std::vector<float> floats(const Npz& z, const std::string& key, const std::vector<int64_t>& shape,
                          const std::string& expected, const std::string& path) {
  const NpyArray& a = npz_get(z, key, path, expected);
  SF_THROW_IF(!a.is_numeric() || a.shape != shape, "{}: '{}' is {} {}, expected {}", path, key,
              dtype_name(a.dtype, a.itemsize), a.shape_str(), expected);
  return a.to_floats();
}

int64_t dim(const Npz& z, const std::string& key, size_t axis, const std::string& path, const std::string& expected) {
  const NpyArray& a = npz_get(z, key, path, expected);
  SF_THROW_IF(a.shape.size() <= axis, "{}: '{}' is {}, expected {}", path, key, a.shape_str(), expected);
  return a.shape[axis];
}

void check_finite(const std::vector<float>& v, const std::string& what, const char* name) {
  for (float x : v) SF_THROW_IF(!std::isfinite(x), "{}: {} contains NaN or Inf", what, name);
}

}  // namespace

void BodyArrays::validate(const std::string& what) const {
  SF_THROW_IF(J < 1 || static_cast<int64_t>(parents.size()) != J, "{}: parents has {} entries, expected J = {}", what,
              parents.size(), J);
  SF_THROW_IF(V < 1, "{}: v_template has no vertices", what);
  auto sized = [&](size_t n, int64_t expected, const char* name, const char* shape) {
    SF_THROW_IF(static_cast<int64_t>(n) != expected, "{}: {} has {} values, expected {} = {}", what, name, n, shape,
                expected);
  };
  sized(v_template.size(), V * 3, "v_template", "[V, 3]");
  sized(shapedirs.size(), V * 3 * S, "shapedirs", "[V, 3, S]");
  SF_THROW_IF(P != 9 * (J - 1), "{}: {} pose-corrective columns, expected 9 (J - 1) = {}", what, P, 9 * (J - 1));
  if (!posedirs.empty()) sized(posedirs.size(), V * 3 * P, "posedirs", "[V, 3, 9 (J - 1)]");
  sized(J_regressor.size(), J * V, "J_regressor", "[J, V]");
  sized(weights.size(), V * J, "weights", "[V, J]");
  SF_THROW_IF(faces.size() % 3 != 0, "{}: faces has {} values, expected [F, 3]", what, faces.size());
  for (int64_t f : faces) SF_THROW_IF(f < 0 || f >= V, "{}: faces index vertex {}, expected 0..{}", what, f, V - 1);
  SF_THROW_IF(parents[0] != -1, "{}: parents[0] = {}, expected -1 (the root)", what, parents[0]);
  for (int64_t j = 1; j < J; ++j)
    SF_THROW_IF(parents[j] < 0 || parents[j] >= j,
                "{}: parents[{}] = {}, expected 0..{} (parents must precede children)", what, j, parents[j], j - 1);
  check_finite(v_template, what, "v_template");
  check_finite(shapedirs, what, "shapedirs");
  check_finite(posedirs, what, "posedirs");
  check_finite(J_regressor, what, "J_regressor");
  check_finite(weights, what, "weights");
  for (int64_t v = 0; v < V; ++v) {
    double sum = 0, lo = 0;
    for (int64_t j = 0; j < J; ++j) sum += weights[v * J + j], lo = std::min<double>(lo, weights[v * J + j]);
    SF_THROW_IF(std::abs(sum - 1) > 1e-3, "{}: weights row {} sums to {:.6g}, expected 1 (LBS weights per vertex)",
                what, v, sum);
    SF_THROW_IF(lo < -1e-6, "{}: weights has negative entries (row {}, min {:.3g})", what, v, lo);
  }
  for (const auto& [layout, r] : keypoint_regressors) {
    SF_THROW_IF(r.names.empty() || r.matrix.size() != r.names.size() * V,
                "{}: keypoint regressor '{}' has {} names and {} values, expected [K, V = {}] for K names", what,
                layout, r.names.size(), r.matrix.size(), V);
    check_finite(r.matrix, what, "a keypoint regressor");
  }
}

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
  return dir + "/" + default_body_cache_file_name();
}

std::string default_body_cache_file_name() {
  return fmt::format("default_body-{}-v{}.npz", SF_DEFAULT_BODY_KEY, kFormat);
}

BodyArrays read_default_body_cache_arrays(const std::string& path) {
  const Npz z = read_npz(path);
  BodyArrays b;
  auto str = [&](const std::string& key) {
    const auto& a = npz_get(z, key, path, "a string");
    SF_THROW_IF(!a.is_string() || a.numel() != 1, "{}: '{}' must be one string", path, key);
    return a.to_strings()[0];
  };
  b.name = str("name");
  b.gender = str("gender");
  b.family = str("family");
  SF_THROW_IF(b.family != "smplh", "{}: family '{}', expected smplh", path, b.family);
  b.V = dim(z, "v_template", 0, path, "[V, 3] float32");
  b.S = dim(z, "shapedirs", 2, path, "[V, 3, S] float32");
  b.parents = npz_get(z, "parents", path, "[J] integers").to_ints();
  b.J = static_cast<int64_t>(b.parents.size());
  b.v_template = floats(z, "v_template", {b.V, 3}, "[V, 3] float32", path);
  b.shapedirs = floats(z, "shapedirs", {b.V, 3, b.S}, "[V, 3, S] float32", path);
  b.J_regressor = floats(z, "J_regressor", {b.J, b.V}, fmt::format("[J = {}, V = {}] float32", b.J, b.V), path);
  b.weights = floats(z, "weights", {b.V, b.J}, fmt::format("[V = {}, J = {}] float32", b.V, b.J), path);
  const NpyArray& faces = npz_get(z, "faces", path, "[F, 3] integers");
  SF_THROW_IF(faces.shape.size() != 2 || faces.shape[1] != 3, "{}: 'faces' is {}, expected [F, 3]", path,
              faces.shape_str());
  b.faces = faces.to_ints();
  const auto cols = npz_get(z, "posedirs_columns", path, "[1] integer").to_ints();
  SF_THROW_IF(cols.size() != 1 || cols[0] < 0, "{}: posedirs_columns must be one count >= 0", path);
  b.P = cols[0];  // the correctives themselves are all zero and not stored
  for (const auto& [key, a] : z) {
    if (key.rfind(kReg, 0) != 0) continue;
    const std::string layout = key.substr(std::strlen(kReg));
    BodyArrays::Regressor r;
    const auto& names = npz_get(z, kNames + layout, path, "strings");
    SF_THROW_IF(!names.is_string(), "{}: '{}{}' must hold strings", path, kNames, layout);
    r.names = names.to_strings();
    const int64_t K = static_cast<int64_t>(r.names.size());
    r.matrix = floats(z, key, {K, b.V}, fmt::format("[K = {}, V = {}] float32", K, b.V), path);
    b.keypoint_regressors[layout] = std::move(r);
  }
  b.validate(path);
  return b;
}

}  // namespace skelformer
