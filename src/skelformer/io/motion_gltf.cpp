#include "skelformer/io/motion_gltf.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using json = nlohmann::json;

// glTF constants.
constexpr int kFloat = 5126, kUnsignedByte = 5121, kUnsignedShort = 5123, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// The binary chunk and the JSON arrays that describe it.
class GlbBuilder {
 public:
  json buffer_views = json::array(), accessors = json::array();
  std::string bin;

  // Appends raw bytes as one buffer view (4-byte aligned); target 0 = none.
  int add_view(const void* data, size_t bytes, int target) {
    while (bin.size() % 4 != 0) bin.push_back('\0');
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}};
    if (target != 0) v["target"] = target;
    bin.append(static_cast<const char*>(data), bytes);
    buffer_views.push_back(v);
    return static_cast<int>(buffer_views.size()) - 1;
  }

  // A float accessor over `values` (count x width floats); min/max per component when `bounds`.
  int add_float(const std::vector<float>& values, int width, const std::string& type, int target, bool bounds) {
    const size_t count = values.size() / width;
    json a = {{"bufferView", add_view(values.data(), values.size() * sizeof(float), target)},
              {"componentType", kFloat}, {"count", count}, {"type", type}};
    if (bounds) {
      std::vector<double> lo(width, std::numeric_limits<double>::infinity()), hi(width, -lo[0]);
      for (size_t i = 0; i < count; ++i)
        for (int k = 0; k < width; ++k) {
          lo[k] = std::min(lo[k], double(values[i * width + k]));
          hi[k] = std::max(hi[k], double(values[i * width + k]));
        }
      a["min"] = lo;
      a["max"] = hi;
    }
    accessors.push_back(a);
    return static_cast<int>(accessors.size()) - 1;
  }

  template <class T>
  int add_integer(const std::vector<T>& values, int component_type, const std::string& type, size_t count, int target) {
    json a = {{"bufferView", add_view(values.data(), values.size() * sizeof(T), target)},
              {"componentType", component_type}, {"count", count}, {"type", type}};
    accessors.push_back(a);
    return static_cast<int>(accessors.size()) - 1;
  }
};

std::vector<float> to_floats(const at::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

void append_u32(std::string& s, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // GLB is little-endian, as the machines this runs on
  s.append(b, 4);
}

}  // namespace

SkinnedAnimation motion_to_skinned_animation(const MotionSequence& motion, const BodyModel& body) {
  SF_THROW_IF(!(motion.fps > 0), "glb export: the frame rate must be > 0, got {}", motion.fps);
  const int64_t J = body.num_joints(), F = motion.num_frames();
  SF_THROW_IF(F < 1, "glb export: the motion has no frames");
  torch::NoGradGuard no_grad;
  auto poses = convert_poses(motion.poses.to(torch::kDouble), BodyFamily::kSMPLH, body.family);  // [F, 3J]
  auto betas = motion.betas.numel() > 0 ? motion.betas.to(torch::kDouble).view({1, -1})
                                        : torch::zeros({1, body.num_betas()}, torch::kDouble);
  betas = pad_betas(body, betas, "glb export").to(body.v_template.dtype());
  SkinnedAnimation a;
  a.rest_vertices = shaped_vertices(body, betas)[0].to(torch::kCPU, torch::kDouble);
  a.rest_joints = rest_joints(body, betas)[0].to(torch::kCPU, torch::kDouble);
  a.faces = body.faces.to(torch::kCPU, torch::kLong);
  a.weights = body.weights.to(torch::kCPU, torch::kDouble);
  a.parents = body.parents;
  a.names = family_joint_names(body.family);
  a.poses = poses;  // format_glb turns them into rotations a block of frames at a time
  a.root_positions = a.rest_joints[0].unsqueeze(0) + motion.trans.to(torch::kCPU, torch::kDouble);
  a.fps = motion.fps;
  return a;
}

std::string format_glb(const SkinnedAnimation& a, const GltfExportOptions& opt, const std::string& what) {
  torch::NoGradGuard no_grad;
  const int64_t J = static_cast<int64_t>(a.parents.size());
  SF_THROW_IF(J < 1 || J > 255, "{}: {} joints (expected 1..255)", what, J);
  SF_THROW_IF(static_cast<int64_t>(a.names.size()) != J, "{}: {} joint names for {} joints", what, a.names.size(), J);
  SF_THROW_IF(a.parents[0] != -1, "{}: joint 0 must be the root", what);
  for (int64_t j = 1; j < J; ++j)
    SF_THROW_IF(a.parents[j] < 0 || a.parents[j] >= j, "{}: joint {} has parent {} (expected one before it)", what, j,
                a.parents[j]);
  for (const auto& n : a.names) SF_THROW_IF(n.empty() || n == "body", "{}: joint name '{}' is reserved or empty", what, n);
  SF_THROW_IF(!a.rest_vertices.defined() || a.rest_vertices.dim() != 2 || a.rest_vertices.size(1) != 3 ||
                  a.rest_vertices.size(0) < 1,
              "{}: rest_vertices must be [V >= 1, 3]", what);
  const int64_t V = a.rest_vertices.size(0);
  SF_THROW_IF(!a.faces.defined() || a.faces.dim() != 2 || a.faces.size(1) != 3 || a.faces.size(0) < 1,
              "{}: faces must be [T >= 1, 3]", what);
  SF_THROW_IF(a.faces.min().item<int64_t>() < 0 || a.faces.max().item<int64_t>() >= V,
              "{}: faces index vertices outside 0..{}", what, V - 1);
  SF_THROW_IF(!a.weights.defined() || a.weights.sizes() != at::IntArrayRef({V, J}), "{}: weights must be [{}, {}]",
              what, V, J);
  SF_THROW_IF(!a.rest_joints.defined() || a.rest_joints.sizes() != at::IntArrayRef({J, 3}),
              "{}: rest_joints must be [{}, 3]", what, J);
  const bool from_poses = !a.rotations.defined();
  if (from_poses) {
    SF_THROW_IF(!a.poses.defined() || a.poses.dim() != 2 || a.poses.size(0) < 1 || a.poses.size(1) != 3 * J,
                "{}: rotations [F, {}, 3, 3] or poses [F >= 1, {}] are needed", what, J, 3 * J);
  } else {
    SF_THROW_IF(a.rotations.dim() != 4 || a.rotations.size(0) < 1 || a.rotations.size(1) != J ||
                    a.rotations.size(2) != 3 || a.rotations.size(3) != 3,
                "{}: rotations must be [F >= 1, {}, 3, 3]", what, J);
  }
  const int64_t F = from_poses ? a.poses.size(0) : a.rotations.size(0);
  // The local rotations of frames [first, first + n) as float64 on the CPU.
  auto rotations_of = [&](int64_t first, int64_t n) {
    if (!from_poses) return a.rotations.narrow(0, first, n).to(torch::kCPU, torch::kDouble);
    return axis_angle_to_matrix(a.poses.narrow(0, first, n).to(torch::kCPU, torch::kDouble).reshape({n, J, 3}));
  };
  SF_THROW_IF(!a.root_positions.defined() || a.root_positions.sizes() != at::IntArrayRef({F, 3}),
              "{}: root_positions must be [{}, 3]", what, F);
  SF_THROW_IF(!(a.fps > 0) || !std::isfinite(a.fps), "{}: the frame rate must be > 0, got {}", what, a.fps);
  SF_THROW_IF(opt.max_influences != 4 && opt.max_influences != 8, "{}: max_influences must be 4 or 8, got {}", what,
              opt.max_influences);
  auto verts = a.rest_vertices.to(torch::kCPU, torch::kDouble);
  auto faces = a.faces.to(torch::kCPU, torch::kLong).contiguous();
  auto weights = a.weights.to(torch::kCPU, torch::kDouble);
  auto rest = a.rest_joints.to(torch::kCPU, torch::kDouble);
  auto root = a.root_positions.to(torch::kCPU, torch::kDouble);
  for (const auto& [t, field] : {std::pair{&verts, "rest_vertices"}, {&weights, "weights"}, {&rest, "rest_joints"},
                                 {&root, "root_positions"}})
    SF_THROW_IF(!torch::isfinite(*t).all().item<bool>(), "{}: {} hold NaN or infinite values", what, field);
  // The rotations a block of frames at a time (their finiteness, then their quaternions): a long motion's
  // [F, J, 3, 3] float64 rotations and their temporaries are never all held.
  constexpr int64_t kBlock = 1024;
  const char* rot_field = from_poses ? "poses" : "rotations";
  for (int64_t first = 0; first < F; first += kBlock)
    SF_THROW_IF(!torch::isfinite(rotations_of(first, std::min(kBlock, F - first))).all().item<bool>(),
                "{}: {} hold NaN or infinite values", what, rot_field);
  SF_THROW_IF((weights < 0).any().item<bool>(), "{}: weights hold negative values", what);

  GlbBuilder b;
  // Vertex normals of the bind pose: area-weighted face normals, summed per vertex.
  auto f0 = faces.select(1, 0), f1 = faces.select(1, 1), f2 = faces.select(1, 2);
  auto p0 = verts.index_select(0, f0), p1 = verts.index_select(0, f1), p2 = verts.index_select(0, f2);
  auto fn = torch::cross(p1 - p0, p2 - p0, 1);  // |fn| = 2 area
  auto normals = torch::zeros({V, 3}, torch::kDouble);
  for (auto& idx : {f0, f1, f2}) normals.index_add_(0, idx, fn);
  auto len = normals.norm(2, 1, true);
  normals = torch::where(len > 1e-20, normals / len.clamp_min(1e-30),
                         torch::tensor({0.0, 1.0, 0.0}, torch::kDouble).expand({V, 3}));  // unused vertices: +Y
  const int pos_acc = b.add_float(to_floats(verts), 3, "VEC3", kArrayBuffer, true);
  const int nrm_acc = b.add_float(to_floats(normals), 3, "VEC3", kArrayBuffer, false);

  // Skinning: each vertex's largest weights (up to max_influences), renormalised; padding slots joint 0, weight 0.
  const int64_t max_nonzero = (weights > 0).sum(1).max().item<int64_t>();
  SF_THROW_IF(max_nonzero < 1, "{}: a vertex has no skinning weight", what);
  SF_THROW_IF(((weights > 0).sum(1) < 1).any().item<bool>(), "{}: a vertex has no skinning weight", what);
  const int sets = (std::min<int64_t>(max_nonzero, opt.max_influences) + 3) / 4;
  const int K = 4 * sets;
  auto top = weights.topk(std::min<int64_t>(K, J), 1);  // values, indices sorted by weight, largest first
  auto tw = std::get<0>(top).contiguous(), tj = std::get<1>(top).contiguous();
  auto twa = tw.accessor<double, 2>();
  auto tja = tj.accessor<int64_t, 2>();
  std::vector<std::vector<uint8_t>> joint_sets(sets, std::vector<uint8_t>(4 * V, 0));
  std::vector<std::vector<float>> weight_sets(sets, std::vector<float>(4 * V, 0.0f));
  for (int64_t v = 0; v < V; ++v) {
    double sum = 0;
    for (int64_t k = 0; k < tw.size(1); ++k) sum += twa[v][k];
    for (int64_t k = 0; k < tw.size(1); ++k) {
      if (twa[v][k] <= 0) continue;
      joint_sets[k / 4][4 * v + k % 4] = static_cast<uint8_t>(tja[v][k]);
      weight_sets[k / 4][4 * v + k % 4] = static_cast<float>(twa[v][k] / sum);
    }
  }
  json attributes = {{"POSITION", pos_acc}, {"NORMAL", nrm_acc}};
  for (int s = 0; s < sets; ++s) {
    attributes["JOINTS_" + std::to_string(s)] =
        b.add_integer(joint_sets[s], kUnsignedByte, "VEC4", static_cast<size_t>(V), kArrayBuffer);
    attributes["WEIGHTS_" + std::to_string(s)] = b.add_float(weight_sets[s], 4, "VEC4", kArrayBuffer, false);
  }
  int idx_acc;
  const int64_t* pf = faces.data_ptr<int64_t>();
  if (V <= 65535) {
    std::vector<uint16_t> idx(pf, pf + faces.numel());
    idx_acc = b.add_integer(idx, kUnsignedShort, "SCALAR", idx.size(), kElementArrayBuffer);
  } else {
    std::vector<uint32_t> idx(pf, pf + faces.numel());
    idx_acc = b.add_integer(idx, kUnsignedInt, "SCALAR", idx.size(), kElementArrayBuffer);
  }
  auto ra = rest.accessor<double, 2>();
  // Inverse bind matrices (column-major): translation(-J_j).
  std::vector<float> ibm;
  for (int64_t j = 0; j < J; ++j) {
    const float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, float(-ra[j][0]), float(-ra[j][1]), float(-ra[j][2]), 1};
    ibm.insert(ibm.end(), m, m + 16);
  }
  const int ibm_acc = b.add_float(ibm, 16, "MAT4", 0, false);

  // Animation: times, per-joint quaternions (x, y, z, w), root translation.
  std::vector<float> times(F);
  for (int64_t f = 0; f < F; ++f) times[f] = static_cast<float>(double(f) / a.fps);
  for (int64_t f = 1; f < F; ++f)
    SF_THROW_IF(!(times[f] > times[f - 1]), "{}: {} frames at {} fps do not give increasing float32 times", what, F,
                a.fps);
  const int time_acc = b.add_float(times, 1, "SCALAR", 0, true);
  // Per joint, every frame's quaternion (x, y, z, w) as float32: [J][F * 4].
  std::vector<std::vector<float>> joint_q(static_cast<size_t>(J), std::vector<float>(static_cast<size_t>(4 * F)));
  at::Tensor previous;  // [J, 4] the last frame's quaternion (w, x, y, z), after its flip
  for (int64_t first = 0; first < F; first += kBlock) {
    const int64_t n = std::min(kBlock, F - first);
    auto q = matrix_to_quaternion(rotations_of(first, n));  // [n, J, 4] (w, x, y, z)
    q = q / q.norm(2, -1, true);
    // Consecutive keys in the same hemisphere, so LINEAR (slerp) takes the short way.
    for (int64_t f = 0; f < n; ++f) {
      if (first + f == 0) continue;
      const at::Tensor before = f > 0 ? q[f - 1] : previous;
      auto flip = ((q[f] * before).sum(-1, true) < 0).to(torch::kDouble);
      q[f] = q[f] * (1 - 2 * flip);
    }
    previous = q[n - 1].clone();
    auto qxyzw = torch::cat({q.slice(2, 1, 4), q.slice(2, 0, 1)}, 2).to(torch::kFloat).contiguous();  // [n, J, 4]
    const float* src = qxyzw.data_ptr<float>();
    for (int64_t f = 0; f < n; ++f)
      for (int64_t j = 0; j < J; ++j)
        std::copy_n(src + (f * J + j) * 4, 4, joint_q[j].begin() + 4 * (first + f));
  }
  json samplers = json::array(), channels = json::array();
  for (int64_t j = 0; j < J; ++j) {
    const int out = b.add_float(joint_q[j], 4, "VEC4", 0, false);
    std::vector<float>().swap(joint_q[j]);  // now in the binary chunk
    samplers.push_back({{"input", time_acc}, {"output", out}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", j}, {"path", "rotation"}}}});
  }
  const int tr_out = b.add_float(to_floats(root), 3, "VEC3", 0, false);
  samplers.push_back({{"input", time_acc}, {"output", tr_out}, {"interpolation", "LINEAR"}});
  channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", 0}, {"path", "translation"}}}});

  // Nodes: the joints (node j = joint j), then the mesh node.
  std::vector<std::vector<int64_t>> children(J);
  for (int64_t j = 1; j < J; ++j) children[a.parents[j]].push_back(j);
  json nodes = json::array();
  for (int64_t j = 0; j < J; ++j) {
    const int64_t p = a.parents[j];
    std::vector<double> t(3);
    for (int k = 0; k < 3; ++k) t[k] = float(p < 0 ? ra[j][k] : ra[j][k] - ra[p][k]);
    json n = {{"name", a.names[j]}, {"translation", t}};
    if (!children[j].empty()) n["children"] = children[j];
    nodes.push_back(n);
  }
  nodes.push_back({{"name", "body"}, {"mesh", 0}, {"skin", 0}});
  std::vector<int64_t> joint_nodes(J);
  std::iota(joint_nodes.begin(), joint_nodes.end(), 0);

  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", opt.generator}};
  doc["scene"] = 0;
  doc["scenes"] = json::array({{{"name", "motion"}, {"nodes", {J, 0}}}});
  doc["nodes"] = nodes;
  doc["materials"] = json::array({{{"name", "body"},
                                   {"pbrMetallicRoughness",
                                    {{"baseColorFactor", {0.8, 0.8, 0.8, 1.0}}, {"metallicFactor", 0.0},
                                     {"roughnessFactor", 0.7}}}}});
  doc["meshes"] = json::array(
      {{{"name", "body"},
        {"primitives", json::array({{{"attributes", attributes}, {"indices", idx_acc}, {"material", 0}, {"mode", 4}}})}}});
  doc["skins"] = json::array({{{"name", "skeleton"}, {"joints", joint_nodes}, {"skeleton", 0},
                               {"inverseBindMatrices", ibm_acc}}});
  doc["animations"] = json::array({{{"name", "motion"}, {"samplers", samplers}, {"channels", channels}}});
  doc["accessors"] = b.accessors;
  doc["bufferViews"] = b.buffer_views;
  while (b.bin.size() % 4 != 0) b.bin.push_back('\0');
  doc["buffers"] = json::array({{{"byteLength", b.bin.size()}}});

  std::string js = doc.dump();
  while (js.size() % 4 != 0) js.push_back(' ');
  std::string out;
  const size_t total = 12 + 8 + js.size() + 8 + b.bin.size();
  SF_THROW_IF(total > std::numeric_limits<uint32_t>::max(), "{}: the glb would be {} bytes (over 4 GiB)", what, total);
  out.reserve(total);
  append_u32(out, 0x46546C67u);  // "glTF"
  append_u32(out, 2);
  append_u32(out, static_cast<uint32_t>(total));
  append_u32(out, static_cast<uint32_t>(js.size()));
  append_u32(out, 0x4E4F534Au);  // "JSON"
  out += js;
  append_u32(out, static_cast<uint32_t>(b.bin.size()));
  append_u32(out, 0x004E4942u);  // "BIN\0"
  out += b.bin;
  return out;
}

void write_glb(const std::string& path, const SkinnedAnimation& a, const GltfExportOptions& options) {
  write_file_atomic(path, format_glb(a, options, path));
}

}  // namespace skelformer
