#include "skelformer/runtime/skelformer_options.h"

#include <nlohmann/json.hpp>

#include <utility>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"

namespace skelformer {
namespace {

using nlohmann::json;

SkelFormerOptions paper_preset() {
  SkelFormerOptions o;  // the struct defaults are the paper's Sec. 4.3 configuration
  o.preset = "paper";
  return o;
}

// Small enough to train on two shared CPU cores in well under an hour (one thread: ~280 samples/s at batch 128
// under heavy load) and to solve thousands of frames per second.
SkelFormerOptions cpu_preset() {
  SkelFormerOptions o;
  o.preset = "cpu";
  o.id_embedding = 16;
  o.hidden = 48;
  o.heads = 4;
  o.ffn = 96;
  o.encoder_blocks = 1;
  o.pose_blocks = 1;
  o.shape_blocks = 1;
  o.head_hidden = 96;
  o.head_blocks = 1;
  return o;
}

SkelFormerOptions tiny_preset() {
  SkelFormerOptions o;
  o.preset = "tiny";
  o.id_embedding = 8;
  o.hidden = 16;
  o.heads = 2;
  o.ffn = 32;
  o.encoder_blocks = 1;
  o.pose_blocks = 1;
  o.shape_blocks = 1;
  o.head_hidden = 32;
  o.head_blocks = 1;
  return o;
}

template <typename T>
void take(json& j, const char* key, T& field, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end()) return;
  try {
    field = it->get<T>();
  } catch (const json::exception& e) {
    SF_THROW("{}: field '{}' has the wrong type ({})", what, key, e.what());
  }
  j.erase(it);
}

}  // namespace

std::vector<std::string> skelformer_preset_names() { return {"paper", "cpu", "tiny"}; }

SkelFormerOptions skelformer_preset(const std::string& name) {
  if (name == "paper") return paper_preset();
  if (name == "cpu") return cpu_preset();
  if (name == "tiny") return tiny_preset();
  SF_THROW("unknown SkelFormer preset '{}' (known: paper, cpu, tiny; or give a JSON config file)", name);
}

void SkelFormerOptions::validate(const std::string& what) const {
  auto positive = [&](int v, const char* name) { SF_THROW_IF(v <= 0, "{}: {} must be > 0, got {}", what, name, v); };
  positive(num_keypoints, "num_keypoints");
  positive(num_joints, "num_joints");
  positive(num_betas, "num_betas");
  positive(id_embedding, "id_embedding");
  positive(hidden, "hidden");
  positive(heads, "heads");
  positive(ffn, "ffn");
  positive(encoder_blocks, "encoder_blocks");
  positive(pose_blocks, "pose_blocks");
  positive(shape_blocks, "shape_blocks");
  positive(head_hidden, "head_hidden");
  SF_THROW_IF(head_blocks < 0, "{}: head_blocks must be >= 0, got {}", what, head_blocks);
  SF_THROW_IF(hidden % heads != 0, "{}: hidden ({}) must be a multiple of heads ({})", what, hidden, heads);
  SF_THROW_IF(kinematic_distance < 0, "{}: kinematic_distance must be >= 0 (0 = off), got {}", what,
              kinematic_distance);
  SF_THROW_IF(!(dropout >= 0.0 && dropout < 1.0), "{}: dropout must be in [0, 1), got {}", what, dropout);
  // Upper bounds: options also come from weights files, and a damaged or hostile one must not make the network's
  // constructor allocate gigabytes. The paper preset is far inside them (~4 M parameters).
  auto at_most = [&](int v, int cap, const char* name) {
    SF_THROW_IF(v > cap, "{}: {} must be <= {}, got {}", what, name, cap, v);
  };
  at_most(num_keypoints, 1024, "num_keypoints");
  at_most(num_joints, 256, "num_joints");
  at_most(num_betas, 512, "num_betas");
  at_most(id_embedding, 2048, "id_embedding");
  at_most(hidden, 2048, "hidden");
  at_most(heads, 64, "heads");
  at_most(ffn, 8192, "ffn");
  at_most(head_hidden, 8192, "head_hidden");
  for (auto [v, name] : {std::pair{encoder_blocks, "encoder_blocks"}, {pose_blocks, "pose_blocks"},
                         {shape_blocks, "shape_blocks"}, {head_blocks, "head_blocks"}})
    at_most(v, 32, name);
  at_most(kinematic_distance, 256, "kinematic_distance");
  // Rough parameter count: attention and feed-forward per block, the heads' hidden layers.
  const double blocks = double(encoder_blocks) + pose_blocks + shape_blocks;
  const double params = blocks * (4.0 * hidden * hidden + 2.0 * hidden * ffn) +
                        (head_blocks + 1.0) * double(head_hidden) * head_hidden + double(num_keypoints) * id_embedding;
  SF_THROW_IF(params > 2e8, "{}: the options describe a network of ~{:.0f} M parameters, more than the 200 M this "
              "program builds", what, params / 1e6);
}

std::string SkelFormerOptions::to_json() const {
  json j = {{"preset", preset},
            {"num_keypoints", num_keypoints},
            {"num_joints", num_joints},
            {"num_betas", num_betas},
            {"id_embedding", id_embedding},
            {"hidden", hidden},
            {"heads", heads},
            {"ffn", ffn},
            {"encoder_blocks", encoder_blocks},
            {"pose_blocks", pose_blocks},
            {"shape_blocks", shape_blocks},
            {"head_hidden", head_hidden},
            {"head_blocks", head_blocks},
            {"kinematic_distance", kinematic_distance},
            {"dropout", dropout},
            {"canonical_frame", canonical_frame},
            {"global_rotations", global_rotations},
            {"per_joint_head", per_joint_head},
            {"per_joint_ffn", per_joint_ffn}};
  return j.dump();
}

SkelFormerOptions SkelFormerOptions::from_json(const std::string& text, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    SF_THROW("{}: not valid JSON ({})", what, e.what());
  }
  SF_THROW_IF(!j.is_object(), "{}: expected a JSON object of SkelFormer options", what);
  SkelFormerOptions o;
  if (auto it = j.find("preset"); it != j.end()) {
    SF_THROW_IF(!it->is_string(), "{}: 'preset' must be a string", what);
    o = skelformer_preset(it->get<std::string>());
    j.erase(it);
  }
  // "kinematic_distance": "off" is accepted as 0.
  if (auto it = j.find("kinematic_distance"); it != j.end() && it->is_string()) {
    SF_THROW_IF(it->get<std::string>() != "off", "{}: kinematic_distance must be an integer or \"off\"", what);
    *it = 0;
  }
  take(j, "num_keypoints", o.num_keypoints, what);
  take(j, "num_joints", o.num_joints, what);
  take(j, "num_betas", o.num_betas, what);
  take(j, "id_embedding", o.id_embedding, what);
  take(j, "hidden", o.hidden, what);
  take(j, "heads", o.heads, what);
  take(j, "ffn", o.ffn, what);
  take(j, "encoder_blocks", o.encoder_blocks, what);
  take(j, "pose_blocks", o.pose_blocks, what);
  take(j, "shape_blocks", o.shape_blocks, what);
  take(j, "head_hidden", o.head_hidden, what);
  take(j, "head_blocks", o.head_blocks, what);
  take(j, "kinematic_distance", o.kinematic_distance, what);
  take(j, "dropout", o.dropout, what);
  take(j, "canonical_frame", o.canonical_frame, what);
  take(j, "global_rotations", o.global_rotations, what);
  take(j, "per_joint_head", o.per_joint_head, what);
  take(j, "per_joint_ffn", o.per_joint_ffn, what);
  if (!j.empty()) {
    std::string keys;
    for (auto& [k, v] : j.items()) keys += (keys.empty() ? "" : ", ") + k;
    SF_THROW("{}: unknown SkelFormer option(s): {}", what, keys);
  }
  o.validate(what);
  return o;
}

SkelFormerOptions load_skelformer_options(const std::string& preset_or_path) {
  for (const auto& p : skelformer_preset_names())
    if (p == preset_or_path) return skelformer_preset(p);
  SF_THROW_IF(!path_exists(preset_or_path),
              "'{}' is neither a SkelFormer preset (paper, cpu) nor an existing JSON config file", preset_or_path);
  return SkelFormerOptions::from_json(read_file(preset_or_path), preset_or_path);
}

}  // namespace skelformer
