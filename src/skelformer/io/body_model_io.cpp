#include "skelformer/io/body_model_io.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <mutex>
#include <optional>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/io/default_body_cache.h"

namespace skelformer {

namespace {

namespace fs = std::filesystem;

const char* kPrefixReg = "kpreg_";
const char* kPrefixNames = "kpnames_";

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// "female" / "male" / "neutral" in a file or folder name (female first: it contains "male").
std::string gender_from_name(const std::string& path) {
  fs::path p(path);
  for (const auto& part : {p.stem().string(), p.parent_path().filename().string()}) {
    std::string s = lower(part);
    if (s.find("female") != std::string::npos) return "female";
    if (s.find("neutral") != std::string::npos) return "neutral";
    if (s.find("male") != std::string::npos) return "male";
  }
  return "";
}

std::string normalise_gender(const std::string& g, const std::string& what) {
  std::string s = lower(g);
  if (s == "f") s = "female";
  if (s == "m") s = "male";
  if (s == "n") s = "neutral";
  SF_THROW_IF(s != "female" && s != "male" && s != "neutral", "{}: gender '{}', expected male, female or neutral",
              what, g);
  return s;
}

at::Tensor float_array(const Npz& z, const std::string& key, const std::string& path, const std::string& expected) {
  const auto& a = npz_get(z, key, path, expected);
  SF_THROW_IF(!a.is_numeric(), "{}: array '{}' holds strings, expected numbers {}", path, key, expected);
  return npy_to_tensor(a, path + ":" + key, at::kFloat);
}

void expect_rank(const at::Tensor& t, int64_t rank, const std::string& path, const std::string& key,
                 const std::string& expected) {
  SF_THROW_IF(t.dim() != rank, "{}: array '{}' has shape {}, expected {}", path, key, shape_string(t.sizes()),
              expected);
}

NpyArray uint32_array(const at::Tensor& t) {
  auto c = t.to(at::kCPU, at::kLong).contiguous();
  NpyArray a;
  a.dtype = DType::kUInt32;
  a.itemsize = 4;
  a.shape = c.sizes().vec();
  a.bytes.resize(size_t(c.numel()) * 4);
  const int64_t* p = c.data_ptr<int64_t>();
  for (int64_t i = 0; i < c.numel(); ++i) {
    SF_CHECK(p[i] >= 0 && p[i] <= int64_t(UINT32_MAX));
    uint32_t v = uint32_t(p[i]);
    std::memcpy(a.bytes.data() + 4 * i, &v, 4);  // little-endian host (x86-64 / aarch64)
  }
  return a;
}

NpyArray float32_array(const at::Tensor& t) { return tensor_to_npy(t.to(at::kCPU, at::kFloat).contiguous()); }

}  // namespace

BodyModel read_body_model_npz(const std::string& path, const std::string& gender_hint) {
  SF_THROW_IF(!path_exists(path), "body model file '{}' does not exist", path);
  SF_THROW_IF(fs::is_directory(path), "body model '{}' is a directory, expected an .npz file (e.g. {}/model.npz)",
              path, path);
  const Npz z = read_npz(path);
  BodyModel m;

  m.v_template = float_array(z, "v_template", path, "[V, 3]");
  expect_rank(m.v_template, 2, path, "v_template", "[V, 3]");
  const int64_t V = m.v_template.size(0);
  m.weights = float_array(z, "weights", path, "[V, J]");
  expect_rank(m.weights, 2, path, "weights", "[V, J]");
  const int64_t J = m.weights.size(1);
  if (J == 24) m.family = BodyFamily::kSMPL;
  else if (J == 52) m.family = BodyFamily::kSMPLH;
  else if (J == 55) m.family = BodyFamily::kSMPLX;
  else SF_THROW("{}: weights has shape {}: J = {} joints matches no body family (24 SMPL, 52 SMPL+H, 55 SMPL-X)",
                path, shape_string(m.weights.sizes()), J);
  const std::string fam = family_name(m.family);

  m.shapedirs = float_array(z, "shapedirs", path, "[V, 3, S]");
  expect_rank(m.shapedirs, 3, path, "shapedirs", fmt::format("[V={}, 3, S]", V));
  if (m.family == BodyFamily::kSMPLX) {
    const int64_t total = m.shapedirs.size(2);
    const int64_t body = total >= 400 ? 300 : std::min<int64_t>(total, 10);
    if (body < total) {
      log_info(fmt::format("{}: SMPL-X shapedirs has {} components: keeping the {} body shape components, dropping {} "
                           "expression components", path, total, body, total - body));
      m.shapedirs = m.shapedirs.narrow(2, 0, body).contiguous();
    }
  }
  m.posedirs = float_array(z, "posedirs", path, fmt::format("[V, 3, {}]", 9 * (J - 1)));
  expect_rank(m.posedirs, 3, path, "posedirs", fmt::format("[V={}, 3, 9*(J-1)={}]", V, 9 * (J - 1)));
  m.J_regressor = float_array(z, "J_regressor", path, fmt::format("[J={}, V={}] (dense)", J, V));
  expect_rank(m.J_regressor, 2, path, "J_regressor", fmt::format("[J={}, V={}] (dense)", J, V));

  const auto& kt = npz_get(z, "kintree_table", path, fmt::format("[2, J={}]", J));
  SF_THROW_IF(!kt.is_numeric() || kt.shape.size() != 2 || kt.shape[0] != 2 || kt.shape[1] != J,
              "{}: array 'kintree_table' has shape {}, expected [2, J={}] integers", path, kt.shape_str(), J);
  auto ktv = kt.to_ints();
  m.parents.resize(J);
  for (int64_t j = 0; j < J; ++j) {
    const int64_t p = ktv[j];
    const int64_t id = ktv[J + j];
    SF_THROW_IF(id != j, "{}: kintree_table[1, {}] = {}, expected {} (joints listed in order)", path, j, id, j);
    m.parents[j] = (p < 0 || p >= J) ? -1 : p;
  }

  const auto& f = npz_get(z, "f", path, "[F, 3] integer");
  SF_THROW_IF(!f.is_numeric() || f.shape.size() != 2 || f.shape[1] != 3, "{}: array 'f' has shape {}, expected [F, 3]",
              path, f.shape_str());
  m.faces = npy_to_tensor(f, path + ":f").to(at::kLong);

  for (const auto& [key, arr] : z) {
    if (key.rfind(kPrefixReg, 0) != 0) continue;
    const std::string layout = key.substr(std::strlen(kPrefixReg));
    KeypointRegressor r;
    r.matrix = float_array(z, key, path, fmt::format("[K, V={}]", V));
    expect_rank(r.matrix, 2, path, key, fmt::format("[K, V={}]", V));
    const auto& names = npz_get(z, kPrefixNames + layout, path, fmt::format("[{}] strings", r.matrix.size(0)));
    SF_THROW_IF(!names.is_string(), "{}: array '{}{}' holds numbers, expected strings", path, kPrefixNames, layout);
    r.names = names.to_strings();
    m.keypoint_regressors[layout] = std::move(r);
  }

  // Name and gender.
  std::string stem = fs::path(path).stem().string();
  std::string gender;
  if (auto it = z.find("gender"); it != z.end() && it->second.is_string() && it->second.numel() == 1)
    gender = normalise_gender(it->second.to_strings()[0], path + ":gender");
  if (gender.empty()) gender = gender_from_name(path);
  if (gender.empty() && !gender_hint.empty()) gender = normalise_gender(gender_hint, "gender hint");
  if (!gender_hint.empty() && gender != normalise_gender(gender_hint, "gender hint"))
    log_warn(fmt::format("{}: the file says gender '{}', the hint '{}'; using '{}'", path, gender, gender_hint, gender));
  m.gender = gender.empty() ? "neutral" : gender;
  m.name = stem == "model" ? fam + "_" + m.gender : stem;

  m.validate(path);
  return m;
}

void write_body_model_npz(const BodyModel& m, const std::string& path) {
  m.validate("write_body_model_npz(" + path + ")");
  const int64_t J = m.num_joints();
  Npz z;
  z["v_template"] = float32_array(m.v_template);
  z["shapedirs"] = float32_array(m.shapedirs);
  z["posedirs"] = float32_array(m.posedirs);
  z["J_regressor"] = float32_array(m.J_regressor);
  z["weights"] = float32_array(m.weights);
  std::vector<int64_t> kt(2 * J);
  for (int64_t j = 0; j < J; ++j) {
    kt[j] = m.parents[j];
    kt[J + j] = j;
  }
  z["kintree_table"] = NpyArray::from_ints(kt, {2, J});
  z["f"] = uint32_array(m.faces);
  z["gender"] = NpyArray::scalar_string(m.gender);
  z["bs_style"] = NpyArray::scalar_string("lbs");
  z["bs_type"] = NpyArray::scalar_string("lrotmin");
  if (J == 52) {
    auto eye = at::eye(45, at::kFloat);
    auto zero = at::zeros({45}, at::kFloat);
    z["hands_componentsl"] = float32_array(eye);
    z["hands_componentsr"] = float32_array(eye);
    z["hands_meanl"] = float32_array(zero);
    z["hands_meanr"] = float32_array(zero);
  }
  for (const auto& [layout, r] : m.keypoint_regressors) {
    z[kPrefixReg + layout] = float32_array(r.matrix);
    z[kPrefixNames + layout] = NpyArray::from_strings(r.names);
  }
  write_npz(path, z, /*compress=*/true);
}

void write_obj(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces) {
  SF_THROW_IF(!vertices.defined() || vertices.dim() != 2 || vertices.size(1) != 3,
              "write_obj({}): vertices must be [V, 3]", path);
  SF_THROW_IF(!faces.defined() || faces.dim() != 2 || faces.size(1) != 3, "write_obj({}): faces must be [F, 3]", path);
  auto v = vertices.detach().to(at::kCPU, at::kDouble).contiguous();
  auto f = faces.to(at::kCPU, at::kLong).contiguous();
  const double* pv = v.data_ptr<double>();
  const int64_t* pf = f.data_ptr<int64_t>();
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "# skelformer mesh: {} vertices, {} faces (metres)\n", v.size(0), f.size(0));
  for (int64_t i = 0; i < v.size(0); ++i)
    fmt::format_to(std::back_inserter(out), "v {:.9g} {:.9g} {:.9g}\n", pv[3 * i], pv[3 * i + 1], pv[3 * i + 2]);
  for (int64_t i = 0; i < f.size(0); ++i)
    fmt::format_to(std::back_inserter(out), "f {} {} {}\n", pf[3 * i] + 1, pf[3 * i + 1] + 1, pf[3 * i + 2] + 1);
  write_file_atomic(path, std::string(out.data(), out.size()));
}

BodyModel load_body_model(const std::string& name_or_path) {
  if (name_or_path.empty() || name_or_path == "default") {
    static std::mutex mu;
    static std::optional<BodyModel> cached;
    std::lock_guard<std::mutex> lock(mu);
    if (!cached) cached = load_default_body_cached();
    return *cached;
  }
  return read_body_model_npz(name_or_path);
}

}  // namespace skelformer
