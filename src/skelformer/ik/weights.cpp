#include "skelformer/ik/weights.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

constexpr const char* kFormat = "skelformer-ik-weights-2";
constexpr const char* kLegacyFormat = "skelformer-ik-weights-1";
constexpr const char* kModelPrefix = "model/";

// Every parameter and buffer of the network by its LibTorch name (parameters first, each set in module order).
std::vector<std::pair<std::string, at::Tensor>> named_tensors(SkelFormer& model) {
  std::vector<std::pair<std::string, at::Tensor>> out;
  for (const auto& p : model->named_parameters(/*recurse=*/true)) out.emplace_back(p.key(), p.value());
  for (const auto& b : model->named_buffers(/*recurse=*/true)) out.emplace_back(b.key(), b.value());
  return out;
}

std::string npz_string(const Npz& npz, const std::string& key, const std::string& path) {
  const NpyArray& a = npz_get(npz, key, path, "a 0-d string");
  SF_THROW_IF(!a.is_string() || a.numel() != 1, "{}: '{}' is {} {}, expected a 0-d string", path, key,
              dtype_name(a.dtype, a.itemsize), a.shape_str());
  return a.to_strings()[0];
}

std::string read_string(torch::serialize::InputArchive& a, const std::string& key, const std::string& path) {
  c10::IValue v;
  SF_THROW_IF(!a.try_read(key, v) || !v.isString(), "{}: not a SkelFormer weights file (no '{}' entry)", path, key);
  return v.toStringRef();
}

}  // namespace

std::string body_fingerprint(const BodyModel& body) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](int64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= static_cast<uint64_t>(v >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  mix(body.num_joints()), mix(body.num_vertices()), mix(body.num_betas());
  for (auto p : body.parents) mix(p);
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .to(torch::kCPU, torch::kDouble).contiguous();
  auto acc = rest.data_ptr<double>();
  for (int64_t i = 0; i < rest.numel(); ++i) mix(static_cast<int64_t>(std::llround(acc[i] * 1e4)));
  std::ostringstream s;
  s << std::hex << h;
  return s.str();
}

void save_skelformer_weights(const std::string& path, SkelFormer& model, const WeightsMeta& meta) {
  Npz npz;
  npz["format"] = NpyArray::scalar_string(kFormat);
  npz["options"] = NpyArray::scalar_string(meta.options.to_json());
  npz["layout"] = NpyArray::scalar_string(meta.layout);
  npz["body_name"] = NpyArray::scalar_string(meta.body_name);
  npz["body_fingerprint"] = NpyArray::scalar_string(meta.body_fingerprint);
  npz["info"] = NpyArray::scalar_string(meta.info);
  npz["parents"] = NpyArray::from_ints(meta.parents, {static_cast<int64_t>(meta.parents.size())});
  for (const auto& [name, t] : named_tensors(model)) {
    SF_CHECK(t.scalar_type() == at::kFloat);  // every tensor of the network is float32 (options.h)
    npz[kModelPrefix + name] = tensor_to_npy(t.detach().to(torch::kCPU));
  }
  // Uncompressed: float weights deflate by a few per cent, and a stored member loads without inflating.
  write_npz(path, npz, /*compress=*/false);
}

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

namespace {
// Checks that parents [J] holds a kinematic tree (every parent precedes its joint).
void check_parents(const std::vector<int64_t>& parents, const std::string& path) {
  for (size_t j = 0; j < parents.size(); ++j)
    SF_THROW_IF(parents[j] < -1 || parents[j] >= static_cast<int64_t>(j),
                "{}: parents[{}] = {}, expected -1 (a root) or a joint that precedes it", path, j, parents[j]);
}

// The string fields of the metadata (options JSON, layout, body name and fingerprint, info), from `get(key)`: the
// same keys in both formats.
template <class Get>
void read_meta_strings(WeightsMeta& meta, const std::string& path, Get&& get) {
  meta.options = SkelFormerOptions::from_json(get("options"), path + ":options");
  meta.layout = get("layout");
  meta.body_name = get("body_name");
  meta.body_fingerprint = get("body_fingerprint");
  meta.info = get("info");
}

LoadedWeights load_weights_archive(const std::string& path) {
  torch::serialize::InputArchive a;
  try {
    a.load_from(path);
  } catch (const c10::Error& e) {
    SF_THROW("{}: cannot read as a LibTorch archive (not a SkelFormer weights file, or damaged): {}", path,
             e.what_without_backtrace());
  }
  LoadedWeights w;
  SF_THROW_IF(read_string(a, "format", path) != kLegacyFormat, "{}: unknown weights format (expected {})", path,
              kLegacyFormat);
  read_meta_strings(w.meta, path, [&](const char* key) { return read_string(a, key, path); });
  at::Tensor parents;
  a.read("parents", parents);
  const int64_t J = w.meta.options.num_joints;
  SF_THROW_IF(parents.scalar_type() != at::kLong || parents.dim() != 1 || parents.numel() != J,
              "{}: 'parents' is {} {}, expected [num_joints={}] int64", path, c10::toString(parents.scalar_type()),
              shape_string(parents.sizes()), J);
  parents = parents.contiguous();
  w.meta.parents = std::vector<int64_t>(parents.data_ptr<int64_t>(), parents.data_ptr<int64_t>() + J);
  check_parents(w.meta.parents, path);
  w.model = SkelFormer(w.meta.options, w.meta.parents);
  torch::serialize::InputArchive sub;
  try {
    a.read("model", sub);
    w.model->load(sub);
  } catch (const c10::Error& e) {
    SF_THROW("{}: the stored network does not match its options ({})", path, e.what_without_backtrace());
  }
  w.model->eval();
  return w;
}

LoadedWeights load_weights_npz(const std::string& path) {
  const Npz npz = read_npz(path);
  LoadedWeights w;
  SF_THROW_IF(!npz.count("format"), "{}: not a SkelFormer weights file (no 'format' array; expected '{}')", path,
              kFormat);
  const std::string format = npz_string(npz, "format", path);
  SF_THROW_IF(format != kFormat, "{}: not a SkelFormer weights file (format '{}', expected '{}')", path, format,
              kFormat);
  read_meta_strings(w.meta, path, [&](const char* key) { return npz_string(npz, key, path); });
  const int64_t J = w.meta.options.num_joints;
  const NpyArray& parents = npz_get(npz, "parents", path, fmt::format("[num_joints={}] int64", J));
  SF_THROW_IF(parents.dtype != DType::kInt64 || parents.shape != std::vector<int64_t>{J},
              "{}: 'parents' is {} {}, expected [num_joints={}] int64", path, dtype_name(parents.dtype, parents.itemsize),
              parents.shape_str(), J);
  w.meta.parents = parents.to_ints();
  check_parents(w.meta.parents, path);
  w.model = SkelFormer(w.meta.options, w.meta.parents);
  torch::NoGradGuard no_grad;
  size_t stored = 0;
  for (const auto& [name, t] : named_tensors(w.model)) {
    const std::string key = kModelPrefix + name, what = path + ":" + key;
    const NpyArray& a = npz_get(npz, key, path, fmt::format("float32 {} for these options", shape_string(t.sizes())));
    SF_THROW_IF(a.dtype != DType::kFloat32 || a.shape != t.sizes().vec(),
                "{}: {} {}, expected float32 {} (the network its options describe)", what,
                dtype_name(a.dtype, a.itemsize), a.shape_str(), shape_string(t.sizes()));
    at::Tensor v = npy_to_tensor(a, what);
    SF_THROW_IF(!torch::isfinite(v).all().item<bool>(), "{}: holds NaN or Inf", what);
    t.copy_(v);
    ++stored;
  }
  const auto is_model_key = [](const auto& kv) { return kv.first.rfind(kModelPrefix, 0) == 0; };
  if (static_cast<size_t>(std::count_if(npz.begin(), npz.end(), is_model_key)) != stored) {
    std::set<std::string> mine;  // every expected array is there, so some array is not the network's
    for (const auto& [name, t] : named_tensors(w.model)) mine.insert(kModelPrefix + name);
    for (const auto& kv : npz)
      SF_THROW_IF(is_model_key(kv) && !mine.count(kv.first),
                  "{}: '{}' is not a tensor of the network its options describe", path, kv.first);
  }
  w.model->eval();
  return w;
}
}  // namespace

LoadedWeights load_skelformer_weights(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "weights file '{}' does not exist", path);
  SF_THROW_IF(is_libtorch_archive(path),
              "{}: a LibTorch archive, not an npz (weights format 1 of SkelFormer-C++ before 2026-12-18 was one); "
              "convert a file you made once with `skelformer data upgrade-weights {} --out NEW.npz`",
              path, path);
  return load_weights_npz(path);
}

LoadedWeights load_legacy_skelformer_weights(const std::string& path) {
  SF_THROW_IF(!path_exists(path), "weights file '{}' does not exist", path);
  // LibTorch's archive reader parses TorchScript source from the zip and trusts it: a damaged file can crash it
  // (fuzz/regressions/ik_weights). Every member's CRC is checked first, so truncation and corruption are refused
  // here; a file crafted to pass the CRCs is still LibTorch's to parse (docs/fuzzing.md).
  verify_zip_file(path);
  try {
    return load_weights_archive(path);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // c10::Error, torch::jit::ErrorReport from a damaged archive's pickle
    SF_THROW("{}: cannot read as a SkelFormer weights file (damaged, or not one): {}", path, e.what());
  }
}

void check_weights_compatible(const WeightsMeta& meta, const BodyModel& body, const std::string& wpath) {
  SF_THROW_IF(body.num_joints() != meta.options.num_joints,
              "weights '{}' predict {} joints but body '{}' has {}", wpath, meta.options.num_joints, body.name,
              body.num_joints());
  SF_THROW_IF(body.parents != meta.parents, "weights '{}' were trained for a different kinematic tree than body '{}'",
              wpath, body.name);
  SF_THROW_IF(body.num_betas() < meta.options.num_betas,
              "weights '{}' predict {} betas but body '{}' has only {} shape components", wpath,
              meta.options.num_betas, body.name, body.num_betas());
  SF_THROW_IF(!body.keypoint_regressors.count(meta.layout),
              "weights '{}' take '{}' keypoints but body '{}' has no keypoint regressor for that layout", wpath,
              meta.layout, body.name);
  const auto& reg = body.keypoint_regressors.at(meta.layout);
  SF_THROW_IF(reg.matrix.size(0) != meta.options.num_keypoints,
              "weights '{}' take {} keypoints but body '{}' regresses {} for '{}'", wpath, meta.options.num_keypoints,
              body.name, reg.matrix.size(0), meta.layout);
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
