#include "skelformer/ik/weights.h"

#include <torch/torch.h>

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

constexpr const char* kFormat = "skelformer-ik-weights-1";

void write_string(torch::serialize::OutputArchive& a, const std::string& key, const std::string& value) {
  a.write(key, c10::IValue(value));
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
  torch::serialize::OutputArchive a;
  write_string(a, "format", kFormat);
  write_string(a, "options", meta.options.to_json());
  write_string(a, "layout", meta.layout);
  write_string(a, "body_name", meta.body_name);
  write_string(a, "body_fingerprint", meta.body_fingerprint);
  write_string(a, "info", meta.info);
  a.write("parents", torch::tensor(meta.parents, torch::kLong));
  torch::serialize::OutputArchive sub;
  model->save(sub);
  a.write("model", sub);
  std::ostringstream bytes;
  a.save_to(bytes);
  write_file_atomic(path, bytes.str());
}

namespace {
LoadedWeights load_weights_archive(const std::string& path) {
  torch::serialize::InputArchive a;
  try {
    a.load_from(path);
  } catch (const c10::Error& e) {
    SF_THROW("{}: cannot read as a LibTorch archive (not a SkelFormer weights file, or damaged): {}", path,
             e.what_without_backtrace());
  }
  LoadedWeights w;
  SF_THROW_IF(read_string(a, "format", path) != kFormat, "{}: unknown weights format (expected {})", path, kFormat);
  w.meta.options = SkelFormerOptions::from_json(read_string(a, "options", path), path + ":options");
  w.meta.layout = read_string(a, "layout", path);
  w.meta.body_name = read_string(a, "body_name", path);
  w.meta.body_fingerprint = read_string(a, "body_fingerprint", path);
  w.meta.info = read_string(a, "info", path);
  at::Tensor parents;
  a.read("parents", parents);
  const int64_t J = w.meta.options.num_joints;
  SF_THROW_IF(parents.scalar_type() != at::kLong || parents.dim() != 1 || parents.numel() != J,
              "{}: 'parents' is {} {}, expected [num_joints={}] int64", path, c10::toString(parents.scalar_type()),
              shape_string(parents.sizes()), J);
  parents = parents.contiguous();
  w.meta.parents = std::vector<int64_t>(parents.data_ptr<int64_t>(), parents.data_ptr<int64_t>() + J);
  for (int64_t j = 0; j < J; ++j)
    SF_THROW_IF(w.meta.parents[j] < -1 || w.meta.parents[j] >= j,
                "{}: parents[{}] = {}, expected -1 (a root) or a joint that precedes it",
                path, j, w.meta.parents[j]);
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
}  // namespace

LoadedWeights load_skelformer_weights(const std::string& path) {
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
