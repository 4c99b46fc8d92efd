// runtime::Network (Eigen) against the LibTorch network it reproduces: the shipped weights and small random
// networks of every option, through forward() and predict() (with and without the mirror test).
#include "skelformer/runtime/network.h"

#include <gtest/gtest.h>
#include <omp.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <thread>

#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/canonical_frame.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/ik/solver.h"
#include "skelformer/ik/weights.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

const std::string kShipped = std::string(SKELFORMER_SOURCE_DIR) + "/weights/" + kDefaultWeightsFile;

// The weights file's "model/<name>" arrays by <name>, as runtime::Network takes them.
std::map<std::string, NpyArray> model_arrays(const std::string& path) {
  std::map<std::string, NpyArray> out;
  for (auto& [key, a] : read_npz(path))
    if (key.rfind("model/", 0) == 0) out.emplace(key.substr(6), a);
  return out;
}

std::vector<int> keypoint_flip() { return get_layout("wholebody65").flip_permutation(); }
std::vector<int64_t> keypoint_flip64() {
  auto f = keypoint_flip();
  return {f.begin(), f.end()};
}

// Plausible inputs: the rest keypoints [K, 3] of the default body under random rotations, scales, translations
// and 3 cm noise; 15% of the keypoints hidden (their values NaN: they must be ignored); frame 0 with nothing
// visible, frame 1 with everything.
struct Inputs {
  at::Tensor kp, vis;            // [B, K, 3] float, [B, K] bool
  std::vector<float> kp_data;    // the same, row-major
  std::vector<uint8_t> vis_data;
};

Inputs make_inputs(const at::Tensor& rest, int64_t B, uint64_t seed) {
  torch::manual_seed(seed);
  const int64_t K = rest.size(0);
  auto R = axis_angle_to_matrix(torch::randn({B, 3}) * 1.5);
  auto kp = torch::matmul(rest.unsqueeze(0), R.transpose(1, 2)) * (1 + 0.05 * torch::randn({B, 1, 1})) +
            0.5 * torch::randn({B, 1, 3}) + 0.03 * torch::randn({B, K, 3});
  auto vis = torch::rand({B, K}) > 0.15;
  vis[0].fill_(false);
  vis[1].fill_(true);
  kp = kp.masked_fill(vis.logical_not().unsqueeze(-1), std::numeric_limits<float>::quiet_NaN()).contiguous();
  Inputs in{kp, vis.contiguous(), {}, {}};
  in.kp_data.assign(kp.data_ptr<float>(), kp.data_ptr<float>() + kp.numel());
  auto v8 = vis.to(torch::kUInt8).contiguous();
  in.vis_data.assign(v8.data_ptr<uint8_t>(), v8.data_ptr<uint8_t>() + v8.numel());
  return in;
}

float max_abs_diff(const at::Tensor& t, const std::vector<float>& v) {
  auto c = t.contiguous().to(torch::kFloat);
  EXPECT_EQ(c.numel(), static_cast<int64_t>(v.size()));
  return (c.view({-1}) - torch::tensor(v)).abs().max().item<float>();
}

struct Diffs {
  float rotations = 0, betas = 0;
};

// Network::forward and predict (mirror off, on) against infer() and predict_with_mirror_test on `in`.
Diffs compare(SkelFormer& model, const runtime::Network& net, const Inputs& in) {
  const int64_t B = in.kp.size(0), J = net.options().num_joints, S = net.options().num_betas;
  std::vector<float> R(B * J * 9), b(B * S);
  Diffs d;
  auto record = [&](const at::Tensor& tR, const at::Tensor& tb, const char* what) {
    EXPECT_TRUE(torch::isfinite(tR).all().item<bool>()) << what;
    const float dr = max_abs_diff(tR, R), db = max_abs_diff(tb, b);
    for (float x : R) ASSERT_TRUE(std::isfinite(x)) << what;
    EXPECT_LT(dr, 1e-4) << what << ": rotations";
    EXPECT_LT(db, 1e-4) << what << ": betas";
    d.rotations = std::max(d.rotations, dr), d.betas = std::max(d.betas, db);
  };
  torch::NoGradGuard ng;
  net.forward(B, in.kp_data.data(), in.vis_data.data(), R.data(), b.data());
  auto out = infer(model, in.kp, in.vis);
  record(out.rotations, out.betas, "forward");
  for (bool mirror : {false, true}) {
    runtime::predict(net, B, in.kp_data.data(), in.vis_data.data(), keypoint_flip(), mirror, R.data(), b.data());
    auto [tR, tb] = predict_with_mirror_test(model, in.kp, in.vis, keypoint_flip64(), mirror);
    record(tR, tb, mirror ? "predict, mirror test" : "predict");
  }
  return d;
}

TEST(RuntimeNetwork, ShippedWeightsMatchLibTorch) {
  auto loaded = load_skelformer_weights(kShipped);
  runtime::Network net(loaded.meta.options, loaded.meta.parents, model_arrays(kShipped), kShipped);
  EXPECT_EQ(net.mean_pose().size(), 52u * 9u);
  // 300 frames: chunks of the forward pass and of predict() end inside the batch.
  auto in = make_inputs(loaded.model->frame_template, 300, 1);
  auto d = compare(loaded.model, net, in);
  std::printf("[shipped weights] max |diff|: rotations %.2e, betas %.2e\n", d.rotations, d.betas);
}

// Small networks of every option, random weights (the heads are perturbed off their zero start, so the outputs
// depend on every layer), written with save_skelformer_weights and read back by both.
TEST(RuntimeNetwork, RandomNetworksOfEveryOptionMatchLibTorch) {
  auto shipped = load_skelformer_weights(kShipped);
  const at::Tensor rest = shipped.model->frame_template;
  const std::vector<std::pair<std::string, std::function<void(SkelFormerOptions&)>>> variants = {
      {"tiny", [](SkelFormerOptions&) {}},
      {"no canonical frame", [](SkelFormerOptions& o) { o.canonical_frame = false; }},
      {"global rotations", [](SkelFormerOptions& o) { o.global_rotations = true; }},
      {"per-joint head", [](SkelFormerOptions& o) { o.per_joint_head = true; }},
      {"per-joint ffn", [](SkelFormerOptions& o) { o.per_joint_ffn = true; }},
      {"kinematic distance off", [](SkelFormerOptions& o) { o.kinematic_distance = 0; }},
      {"2 blocks", [](SkelFormerOptions& o) { o.encoder_blocks = o.pose_blocks = o.shape_blocks = o.head_blocks = 2; }},
      {"no head blocks, other widths",
       [](SkelFormerOptions& o) {
         o.head_blocks = 0, o.id_embedding = 5, o.hidden = 24, o.heads = 3, o.ffn = 40, o.head_hidden = 20;
         o.num_betas = 10;
       }},
      {"everything",
       [](SkelFormerOptions& o) {
         o.global_rotations = o.per_joint_head = o.per_joint_ffn = true;
         o.encoder_blocks = o.pose_blocks = o.shape_blocks = 2;
         o.kinematic_distance = 2;
       }},
  };
  const auto& parents = family_parents(BodyFamily::kSMPLH);
  int index = 0;
  for (const auto& [name, change] : variants) {
    SCOPED_TRACE(name);
    auto o = skelformer_preset("tiny");
    change(o);
    torch::manual_seed(100 + index);
    SkelFormer model(o, parents);
    model->set_mean_pose(axis_angle_to_matrix(torch::randn({52, 3}) * 0.3));
    model->set_canonical_frame(rest, canonical_frame_weights("wholebody65"));
    {
      torch::NoGradGuard ng;
      for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.1);
    }
    WeightsMeta meta;
    meta.options = o;
    meta.parents = parents;
    const std::string path = ::testing::TempDir() + "runtime_network_test_" + std::to_string(index++) + ".npz";
    save_skelformer_weights(path, model, meta);
    auto loaded = load_skelformer_weights(path);
    runtime::Network net(loaded.meta.options, loaded.meta.parents, model_arrays(path), path);
    auto d = compare(loaded.model, net, make_inputs(rest, 150, 7 + index));
    std::printf("[%s] max |diff|: rotations %.2e, betas %.2e\n", name.c_str(), d.rotations, d.betas);
    std::remove(path.c_str());
  }
}

// The untrained network (zero output heads) answers the mean pose, also for a frame with nothing visible (the
// canonical frame is then the identity).
TEST(RuntimeNetwork, ZeroHeadsGiveTheMeanPose) {
  auto shipped = load_skelformer_weights(kShipped);
  auto o = skelformer_preset("tiny");
  torch::manual_seed(3);
  SkelFormer model(o, family_parents(BodyFamily::kSMPLH));
  auto mean = axis_angle_to_matrix(torch::randn({52, 3}) * 0.3);
  model->set_mean_pose(mean);
  model->set_canonical_frame(shipped.model->frame_template, canonical_frame_weights("wholebody65"));
  const std::string path = ::testing::TempDir() + "runtime_network_zero.npz";
  save_skelformer_weights(path, model, {o, "wholebody65", "", "", family_parents(BodyFamily::kSMPLH), ""});
  runtime::Network net(o, family_parents(BodyFamily::kSMPLH), model_arrays(path), path);
  std::remove(path.c_str());
  auto in = make_inputs(shipped.model->frame_template, 2, 5);  // frame 0: nothing visible
  std::vector<float> R(2 * 52 * 9), b(2 * 16);
  net.forward(2, in.kp_data.data(), in.vis_data.data(), R.data(), b.data());
  auto expected = mean.contiguous();
  for (int64_t j = 0; j < 52 * 9; ++j) EXPECT_NEAR(R[j], expected.data_ptr<float>()[j], 1e-6) << j;
  for (float x : b) EXPECT_EQ(x, 0.0f);
  EXPECT_GT(max_abs_diff(mean.unsqueeze(0).expand({2, 52, 3, 3}), R), 1e-3);  // frame 1's root is turned
}

TEST(RuntimeNetwork, MissingMisshapedOrExtraArraysAreErrors) {
  auto o = skelformer_preset("tiny");
  torch::manual_seed(4);
  const auto& parents = family_parents(BodyFamily::kSMPLH);
  SkelFormer model(o, parents);
  const std::string path = ::testing::TempDir() + "runtime_network_errors.npz";
  save_skelformer_weights(path, model, {o, "wholebody65", "", "", parents, ""});
  const auto good = model_arrays(path);
  std::remove(path.c_str());
  EXPECT_NO_THROW(runtime::Network(o, parents, good, "w.npz"));
  auto message = [&](const std::map<std::string, NpyArray>& arrays, const std::vector<int64_t>& p) {
    try {
      runtime::Network(o, p, arrays, "w.npz");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto missing = good;
  missing.erase("encoder.0.norm1.weight");
  auto m = message(missing, parents);
  EXPECT_NE(m.find("w.npz"), std::string::npos) << m;
  EXPECT_NE(m.find("'model/encoder.0.norm1.weight'"), std::string::npos) << m;
  EXPECT_NE(m.find("[16]"), std::string::npos) << m;
  auto misshaped = good;
  misshaped["pose_head.output.weight"] = NpyArray::from_floats(std::vector<float>(9 * 31), {9, 31});
  m = message(misshaped, parents);
  EXPECT_NE(m.find("'model/pose_head.output.weight'"), std::string::npos) << m;
  EXPECT_NE(m.find("[9, 31], expected float32 [9, 32]"), std::string::npos) << m;
  auto as_double = good;
  as_double["shape_query"] = NpyArray::from_doubles(std::vector<double>(16), {1, 16});
  m = message(as_double, parents);
  EXPECT_NE(m.find("'model/shape_query' is float64 [1, 16], expected float32 [1, 16]"), std::string::npos) << m;
  auto not_finite = good;
  auto nan = good.at("mean_pose").to_floats();
  nan[4] = std::numeric_limits<float>::quiet_NaN();
  not_finite["mean_pose"] = NpyArray::from_floats(nan, {52, 3, 3});
  m = message(not_finite, parents);
  EXPECT_NE(m.find("'model/mean_pose' holds NaN or Inf"), std::string::npos) << m;
  auto extra = good;
  extra["joint_head.w_in"] = NpyArray::from_floats({1.f}, {1});
  m = message(extra, parents);
  EXPECT_NE(m.find("'model/joint_head.w_in' is not an array of the network"), std::string::npos) << m;
  m = message(good, std::vector<int64_t>(parents.begin(), parents.end() - 1));
  EXPECT_NE(m.find("51 joints"), std::string::npos) << m;
  // The mirror test needs SMPL+H joints and a flip permutation of K entries.
  runtime::Network net(o, parents, good, "w.npz");
  std::vector<float> kp(65 * 3), R(52 * 9), b(16);
  std::vector<uint8_t> vis(65, 1);
  EXPECT_THROW(runtime::predict(net, 1, kp.data(), vis.data(), {0, 1}, true, R.data(), b.data()), Error);
}

// The answer does not depend on how the frames are split into chunks and threads.
TEST(RuntimeNetwork, ChunksAndThreadsGiveTheSameAnswer) {
  auto loaded = load_skelformer_weights(kShipped);
  runtime::Network net(loaded.meta.options, loaded.meta.parents, model_arrays(kShipped), kShipped);
  auto in = make_inputs(loaded.model->frame_template, 333, 9);
  const int64_t B = 333, J = 52, S = 16;
  std::vector<float> R1(B * J * 9), b1(B * S), R2(R1.size()), b2(b1.size());
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  runtime::predict(net, B, in.kp_data.data(), in.vis_data.data(), keypoint_flip(), true, R1.data(), b1.data());
  omp_set_num_threads(std::max(2, threads));
  runtime::predict(net, B, in.kp_data.data(), in.vis_data.data(), keypoint_flip(), true, R2.data(), b2.data());
  omp_set_num_threads(threads);
  EXPECT_EQ(R1, R2);
  EXPECT_EQ(b1, b2);
  // Frame by frame (chunks of one) against the whole batch.
  std::vector<float> R3(J * 9), b3(S);
  float dr = 0;
  for (int64_t f = 0; f < B; f += 37) {
    std::vector<float> R1f(R1.begin() + f * J * 9, R1.begin() + (f + 1) * J * 9);
    runtime::predict(net, 1, in.kp_data.data() + f * 65 * 3, in.vis_data.data() + f * 65, keypoint_flip(), true,
                     R3.data(), b3.data());
    for (size_t i = 0; i < R3.size(); ++i) dr = std::max(dr, std::abs(R3[i] - R1f[i]));
  }
  EXPECT_LT(dr, 1e-5);
}

// Speed at the solver's scale (printed, not asserted: it depends on the machine) on 2 threads, or every core
// (Debian's LibTorch starts with one; at::set_num_threads sets OpenMP's count too); the answers are compared.
// Many chunks spread over two threads (the batch path solve takes) against LibTorch's batch-parallel inference.
// The timing of the same call is benchmarks/ik_bench.cpp's RuntimePredict.
TEST(RuntimeNetwork, ManyChunksOverThreadsMatchLibTorch) {
  const int threads_before = at::get_num_threads();
  at::set_num_threads(static_cast<int>(std::max(2u, std::thread::hardware_concurrency())));
  auto loaded = load_skelformer_weights(kShipped);
  runtime::Network net(loaded.meta.options, loaded.meta.parents, model_arrays(kShipped), kShipped);
  const int64_t B = 1100, J = 52, S = 16;  // 8 full chunks of 128 and a partial one
  auto in = make_inputs(loaded.model->frame_template, B, 11);
  std::vector<float> R(B * J * 9), b(B * S);
  for (bool mirror : {true, false}) {
    runtime::predict(net, B, in.kp_data.data(), in.vis_data.data(), keypoint_flip(), mirror, R.data(), b.data());
    const auto ref = predict_with_mirror_test(loaded.model, in.kp, in.vis, keypoint_flip64(), mirror);
    EXPECT_LT(max_abs_diff(ref.first, R), 1e-4) << "mirror " << mirror;
    EXPECT_LT(max_abs_diff(ref.second, b), 1e-4) << "mirror " << mirror;
  }
  at::set_num_threads(threads_before);
}

}  // namespace
}  // namespace skelformer
