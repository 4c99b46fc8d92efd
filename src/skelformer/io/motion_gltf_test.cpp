#include "skelformer/io/motion_gltf.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <unistd.h>

#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/export_frame.h"
#include "skelformer/io/export_test_motion.h"

#ifdef SKELFORMER_HAVE_TINYGLTF
#include <tiny_gltf.h>
#endif

namespace skelformer {
namespace {

namespace fs = std::filesystem;

const BodyModel& default_body() {
  static const BodyModel m = load_body_model("default");
  return m;
}

std::string temp_path(const std::string& name) {
  auto dir = fs::temp_directory_path() / ("skelformer_gltf_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

// The test motion in the export frame, its glb, and the FK joints after the change of axes.
struct Fixture {
  MotionSequence motion;      // world (Z up)
  ExportFrame frame;
  SkinnedAnimation anim;      // export frame
  at::Tensor joints;          // [F, 52, 3] float64 FK joints in the export frame
};

const Fixture& fixture() {
  static const Fixture fx = [] {
    Fixture f;
    const auto& body = default_body();
    f.motion = export_testing::z_up_motion(10, 25.0);
    f.frame = export_frame_for_motion(f.motion, body, {});
    f.anim = motion_to_skinned_animation(to_export_frame(f.motion, body, f.frame), body);
    ForwardOptions fo;
    fo.vertices = false;
    auto out = forward_axis_angle(body, f.motion.poses, f.motion.betas, f.motion.trans, fo);
    f.joints = apply_export_frame(f.frame, out.joints);
    return f;
  }();
  return fx;
}

TEST(MotionGltf, BadInputIsAnErrorNamingTheField) {
  auto a = fixture().anim;
  a.fps = 0;
  try {
    format_glb(a, {}, "x.glb");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("x.glb"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame rate"), std::string::npos) << e.what();
  }
  a = fixture().anim;
  a.root_positions = a.root_positions.clone();
  a.root_positions[1][2] = NAN;
  EXPECT_THROW(format_glb(a, {}), Error);
  a = fixture().anim;
  a.names.pop_back();
  EXPECT_THROW(format_glb(a, {}), Error);
  EXPECT_THROW(write_glb("/nonexistent-dir/x.glb", fixture().anim), Error);
}

TEST(MotionGltf, GlbHeaderAndChunksAreWellFormed) {
  auto bytes = format_glb(fixture().anim, {});
  ASSERT_GT(bytes.size(), 28u);
  uint32_t h[5];
  std::memcpy(h, bytes.data(), sizeof(h));
  EXPECT_EQ(h[0], 0x46546C67u);
  EXPECT_EQ(h[1], 2u);
  EXPECT_EQ(h[2], bytes.size());
  EXPECT_EQ(h[3] % 4, 0u);
  EXPECT_EQ(h[4], 0x4E4F534Au);
  EXPECT_EQ(bytes.size() % 4, 0u);
}

#ifdef SKELFORMER_HAVE_TINYGLTF

template <class T>
std::vector<T> read_accessor(const tinygltf::Model& m, int index, int components) {
  const auto& acc = m.accessors.at(index);
  const auto& view = m.bufferViews.at(acc.bufferView);
  const auto& buf = m.buffers.at(view.buffer);
  const size_t stride = view.byteStride ? view.byteStride : components * sizeof(T);
  std::vector<T> out(acc.count * components);
  for (size_t i = 0; i < acc.count; ++i)
    std::memcpy(&out[i * components], buf.data.data() + view.byteOffset + acc.byteOffset + i * stride,
                components * sizeof(T));
  return out;
}

// Loads the glb with tinygltf, then removes the file.
tinygltf::Model load(const std::string& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = loader.LoadBinaryFromFile(&model, &err, &warn, path);
  EXPECT_TRUE(ok) << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  std::error_code ec;
  fs::remove(path, ec);
  fs::remove(fs::path(path).parent_path(), ec);  // the per-process folder, once empty
  return model;
}

// 4x4 column-major float -> row-major double tensor.
at::Tensor mat4(const float* p) {
  auto t = torch::empty({4, 4}, torch::kDouble);
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) t[r][c] = p[4 * c + r];
  return t;
}

TEST(MotionGltf, ParsesBackWithTheBodysJointsAndCounts) {
  const auto& fx = fixture();
  const auto path = temp_path("motion.glb");
  write_glb(path, fx.anim);
  auto m = load(path);
  const auto& body = default_body();
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  const int64_t V = body.num_vertices(), T = body.num_faces(), F = fx.motion.num_frames();
  ASSERT_EQ(m.skins.size(), 1u);
  ASSERT_EQ(m.skins[0].joints.size(), 52u);
  for (int j = 0; j < 52; ++j) {
    const auto& node = m.nodes.at(m.skins[0].joints[j]);
    EXPECT_EQ(node.name, names[j]);
    for (int c : node.children) EXPECT_EQ(body.parents.at(c), j) << names[c];
  }
  ASSERT_EQ(m.nodes.size(), 53u);
  EXPECT_EQ(m.nodes[52].mesh, 0);
  EXPECT_EQ(m.nodes[52].skin, 0);
  EXPECT_TRUE(m.nodes[52].translation.empty() && m.nodes[52].rotation.empty() && m.nodes[52].matrix.empty());
  ASSERT_EQ(m.meshes.size(), 1u);
  const auto& prim = m.meshes[0].primitives.at(0);
  for (const char* a : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) {
    ASSERT_TRUE(prim.attributes.count(a)) << a;
    EXPECT_EQ(m.accessors[prim.attributes.at(a)].count, size_t(V)) << a;
  }
  EXPECT_EQ(m.accessors[prim.indices].count, size_t(3 * T));
  EXPECT_EQ(m.accessors[m.skins[0].inverseBindMatrices].count, 52u);
  ASSERT_EQ(m.animations.size(), 1u);
  const auto& anim = m.animations[0];
  EXPECT_EQ(anim.channels.size(), 53u);
  for (const auto& s : anim.samplers) {
    EXPECT_EQ(m.accessors[s.input].count, size_t(F));
    EXPECT_EQ(m.accessors[s.output].count, size_t(F));
    EXPECT_EQ(s.interpolation, "LINEAR");
  }
  auto times = read_accessor<float>(m, anim.samplers[0].input, 1);
  EXPECT_FLOAT_EQ(times.back(), float((F - 1) / 25.0));
  // Bind pose = the shaped rest mesh: positions match, normals are unit, the weights sum to 1.
  auto pos = read_accessor<float>(m, prim.attributes.at("POSITION"), 3);
  auto shaped = shaped_vertices(body, fx.motion.betas.to(torch::kFloat).unsqueeze(0))[0].contiguous();
  EXPECT_TRUE(torch::allclose(torch::from_blob(pos.data(), {V, 3}, torch::kFloat), shaped, 1e-6, 1e-6));
  auto nrm = read_accessor<float>(m, prim.attributes.at("NORMAL"), 3);
  auto nn = torch::from_blob(nrm.data(), {V, 3}, torch::kFloat).norm(2, 1);
  EXPECT_LT((nn - 1).abs().max().item<float>(), 1e-5);
  auto wsum = torch::zeros({V}, torch::kDouble);
  for (int s = 0; prim.attributes.count("WEIGHTS_" + std::to_string(s)); ++s) {
    auto w = read_accessor<float>(m, prim.attributes.at("WEIGHTS_" + std::to_string(s)), 4);
    wsum += torch::from_blob(w.data(), {V, 4}, torch::kFloat).to(torch::kDouble).sum(1);
  }
  EXPECT_LT((wsum - 1).abs().max().item<double>(), 1e-6);
}

// World transforms [J, 4, 4] of the joint nodes from their local TRS (rotation quaternions x, y, z, w).
at::Tensor node_world(const tinygltf::Model& m, const std::vector<at::Tensor>& local_r,
                      const std::vector<at::Tensor>& local_t) {
  const int64_t J = static_cast<int64_t>(local_r.size());
  std::vector<int64_t> parent(J, -1);
  for (int64_t j = 0; j < J; ++j)
    for (int c : m.nodes[j].children) parent[c] = j;
  std::vector<at::Tensor> G(J);
  for (int64_t j = 0; j < J; ++j) {  // parents come first (node j = joint j)
    auto L = torch::eye(4, torch::kDouble);
    L.slice(0, 0, 3).slice(1, 0, 3).copy_(local_r[j]);
    L.slice(0, 0, 3).select(1, 3).copy_(local_t[j]);
    G[j] = parent[j] < 0 ? L : torch::matmul(G[parent[j]], L);
  }
  return torch::stack(G);
}

TEST(MotionGltf, InverseBindMatricesUndoTheBindPose) {
  const auto path = temp_path("bind.glb");
  write_glb(path, fixture().anim);
  auto m = load(path);
  std::vector<at::Tensor> r, t;
  for (int j = 0; j < 52; ++j) {
    r.push_back(torch::eye(3, torch::kDouble));
    const auto& tr = m.nodes[j].translation;
    t.push_back(tr.empty() ? torch::zeros({3}, torch::kDouble) : torch::tensor(tr, torch::kDouble));
    EXPECT_TRUE(m.nodes[j].rotation.empty());
  }
  auto G = node_world(m, r, t);
  auto ibm = read_accessor<float>(m, m.skins[0].inverseBindMatrices, 16);
  for (int j = 0; j < 52; ++j) {
    auto P = torch::matmul(mat4(&ibm[16 * j]), G[j]);
    EXPECT_TRUE(torch::allclose(P, torch::eye(4, torch::kDouble), 1e-6, 1e-6)) << j << "\n" << P;
  }
}

TEST(MotionGltf, AnimatedJointsAreTheBodysFkJointsInTheExportFrame) {
  const auto& fx = fixture();
  const auto path = temp_path("anim.glb");
  write_glb(path, fx.anim);
  auto m = load(path);
  const auto& anim = m.animations[0];
  const int64_t F = fx.motion.num_frames();
  std::vector<std::vector<float>> rot(52);
  std::vector<float> root_t;
  for (const auto& ch : anim.channels) {
    const int out = anim.samplers[ch.sampler].output;
    if (ch.target_path == "rotation") rot.at(ch.target_node) = read_accessor<float>(m, out, 4);
    if (ch.target_path == "translation") {
      EXPECT_EQ(ch.target_node, 0);
      root_t = read_accessor<float>(m, out, 3);
    }
  }
  ASSERT_EQ(root_t.size(), size_t(3 * F));
  double worst = 0;
  for (int64_t f : {int64_t(0), F / 2, F - 1}) {
    std::vector<at::Tensor> r, t;
    for (int j = 0; j < 52; ++j) {
      ASSERT_EQ(rot[j].size(), size_t(4 * F)) << j;
      const float* q = &rot[j][4 * f];
      EXPECT_NEAR(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, 1e-6);
      r.push_back(quaternion_to_matrix(torch::tensor({double(q[3]), double(q[0]), double(q[1]), double(q[2])},
                                                     torch::kDouble)));
      const auto& tr = m.nodes[j].translation;
      t.push_back(j == 0 ? torch::tensor({double(root_t[3 * f]), double(root_t[3 * f + 1]), double(root_t[3 * f + 2])},
                                         torch::kDouble)
                         : torch::tensor(tr, torch::kDouble));
    }
    auto G = node_world(m, r, t);
    auto err = (G.slice(1, 0, 3).select(2, 3) - fx.joints[f]).norm(2, -1).max().item<double>();
    worst = std::max(worst, err);
    EXPECT_LT(err, 1e-3) << "frame " << f;
  }
  std::printf("worst animated joint error %.2e m\n", worst);
  // The export frame put the body upright: the neck is above the pelvis.
  EXPECT_GT((fx.joints.select(1, 12) - fx.joints.select(1, 0)).select(1, 1).min().item<double>(), 0.2);
}

#else

TEST(MotionGltf, ParsesBackWithTheBodysJointsAndCounts) {
  GTEST_SKIP() << "tinygltf (libtinygltf-dev) was not found at configure time; scripts/setup.sh installs it";
}

#endif

}  // namespace
}  // namespace skelformer
