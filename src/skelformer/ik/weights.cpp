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

std::string read_string(torch::serialize::InputArchive& a, const std::string& key, const std::string& path) {
  c10::IValue v;
  SF_THROW_IF(!a.try_read(key, v) || !v.isString(), "{}: not a SkelFormer weights file (no '{}' entry)", path, key);
  return v.toStringRef();
}

}  // namespace

std::string body_fingerprint(const BodyModel& body) {
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options()))
                  .to(torch::kCPU, torch::kDouble).contiguous();
  return body_fingerprint(body.num_joints(), body.num_vertices(), body.num_betas(), body.parents,
                          std::vector<double>(rest.data_ptr<double>(), rest.data_ptr<double>() + rest.numel()));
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
  WeightsFile file = read_weights_file(path);  // metadata, tree, float32 and finite arrays (runtime/weights_file.h)
  LoadedWeights w;
  w.meta = std::move(file.meta);
  w.model = SkelFormer(w.meta.options, w.meta.parents);
  torch::NoGradGuard no_grad;
  size_t stored = 0;
  for (const auto& [name, t] : named_tensors(w.model)) {
    const std::string key = kModelPrefix + name, what = path + ":" + key;
    auto it = file.arrays.find(name);
    SF_THROW_IF(it == file.arrays.end(), "{}: missing array '{}' (float32 {} for these options)", path, key,
                shape_string(t.sizes()));
    const NpyArray& a = it->second;
    SF_THROW_IF(a.shape != t.sizes().vec(), "{}: {} {}, expected float32 {} (the network its options describe)", what,
                dtype_name(a.dtype, a.itemsize), a.shape_str(), shape_string(t.sizes()));
    t.copy_(npy_to_tensor(a, what));
    ++stored;
  }
  if (file.arrays.size() != stored) {
    std::set<std::string> mine;  // every expected array is there, so some array is not the network's
    for (const auto& [name, t] : named_tensors(w.model)) mine.insert(name);
    for (const auto& kv : file.arrays)
      SF_THROW_IF(!mine.count(kv.first), "{}: '{}{}' is not a tensor of the network its options describe", path,
                  kModelPrefix, kv.first);
  }
  w.model->eval();
  return w;
}
}  // namespace

LoadedWeights load_skelformer_weights(const std::string& path) { return load_weights_npz(path); }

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

}  // namespace skelformer
