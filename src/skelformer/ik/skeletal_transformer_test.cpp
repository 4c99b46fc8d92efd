#include "skelformer/ik/skeletal_transformer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

std::vector<int64_t> smplh_parents() { return family_parents(BodyFamily::kSMPLH); }

TEST(KinematicMask, DistancesFollowTheTree) {
  auto d = kinematic_distances(smplh_parents());
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{52, 52}));
  EXPECT_EQ(d[0][0].item<int64_t>(), 0);
  EXPECT_EQ(d[0][1].item<int64_t>(), 1);
  EXPECT_EQ(d[1][2].item<int64_t>(), 2);      // L hip - pelvis - R hip
  EXPECT_EQ(d[4][5].item<int64_t>(), 4);      // knees
  EXPECT_EQ(d[20][22].item<int64_t>(), 1);    // L wrist - L index1
  EXPECT_EQ(d[22][25].item<int64_t>(), 2);    // index1 - wrist - middle1
  EXPECT_TRUE(torch::equal(d, d.t()));
  auto bias = kinematic_attention_bias(smplh_parents(), 4);
  EXPECT_EQ(bias[4][5].item<float>(), static_cast<float>(kBlockedLogit));  // distance 4 is not < 4
  EXPECT_EQ(bias[1][2].item<float>(), 0.0f);
  EXPECT_FALSE(kinematic_attention_bias(smplh_parents(), 0).defined());
}

// With global_rotations the untrained model (zero heads) still answers the mean pose's local rotations, and a
// trained head's output dG_j turns joint j in the body frame: its children keep their body-frame rotations.
TEST(GlobalRotations, ZeroHeadsGiveTheMeanPoseAndLocalsFollowTheTree) {
  torch::manual_seed(6);
  auto o = skelformer_preset("tiny");
  o.global_rotations = true;
  o.canonical_frame = false;
  SkelFormer model(o, smplh_parents());
  auto mean = axis_angle_to_matrix(torch::randn({52, 3}) * 0.4);
  model->set_mean_pose(mean);
  model->eval();
  torch::NoGradGuard ng;
  auto out = model->forward(torch::randn({3, 65, 3}), torch::ones({3, 65}, torch::kBool));
  EXPECT_TRUE(torch::allclose(out.rotations, mean.expand({3, 52, 3, 3}), 1e-5, 1e-5));
  // A bias on the head's output for one joint: only that joint and its children's locals change.
  model->pose_head->output->bias.copy_(torch::tensor({0.f, -0.3f, 0.f, 0.3f, 0.f, 0.f, 0.f, 0.f, 0.f}));
  auto turned = model->forward(torch::randn({1, 65, 3}), torch::ones({1, 65}, torch::kBool)).rotations[0];
  // Every joint got the same body-frame turn dG, so a child's local is G_p^T G_c with both turned alike.
  auto dG = svd_orthogonalize(torch::eye(3) + torch::tensor({0.f, -0.3f, 0.f, 0.3f, 0.f, 0.f, 0.f, 0.f, 0.f}).view({3, 3}));
  EXPECT_TRUE(torch::allclose(turned[0], torch::matmul(mean[0], dG), 1e-5, 1e-5));
  auto G1 = torch::matmul(mean[0], mean[3]);  // spine1 in the body frame (parent: pelvis)
  EXPECT_TRUE(torch::allclose(turned[3],
                              torch::matmul(torch::matmul(mean[0], dG).t(), torch::matmul(G1, dG)), 1e-5, 1e-5));
  EXPECT_THROW(SkelFormer(o, std::vector<int64_t>(52, 0)), Error);
}

// per_joint_head / per_joint_ffn: grown from a trained shared model it computes the same answer; then each
// joint's head is its own (changing joint 5's output bias turns joint 5 only), and the options round-trip.
TEST(PerJointLayers, GrowFromTheSharedModelAndSpecialisePerJoint) {
  torch::manual_seed(8);
  auto o = skelformer_preset("tiny");
  SkelFormer shared(o, smplh_parents());
  shared->set_mean_pose(axis_angle_to_matrix(torch::randn({52, 3}) * 0.3));
  {
    torch::NoGradGuard ng;
    for (auto& p : shared->parameters()) p.add_(torch::randn_like(p) * 0.05);  // "trained" weights
  }
  shared->eval();
  auto target = o;
  target.per_joint_head = true;
  target.per_joint_ffn = true;
  auto grown = grow_per_joint(shared, target);
  grown->eval();
  EXPECT_TRUE(grown->options.per_joint_head);
  EXPECT_FALSE(grown->pose_head);
  EXPECT_TRUE(grown->pose_decoder[0]->as<DecoderBlock>()->grouped_ffn);
  EXPECT_FALSE(grown->shape_decoder[0]->as<DecoderBlock>()->grouped_ffn);  // one query: stays shared
  EXPECT_GT(grown->num_parameters(), shared->num_parameters());
  torch::NoGradGuard ng;
  auto kp = torch::randn({4, 65, 3}) * 0.3;
  auto vis = torch::rand({4, 65}) > 0.2;
  auto a = shared->forward(kp, vis), b = grown->forward(kp, vis);
  EXPECT_TRUE(torch::allclose(a.rotations, b.rotations, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(a.betas, b.betas, 1e-5, 1e-5));
  grown->joint_head->b_out[5].add_(0.3);
  auto c = grown->forward(kp, vis);
  auto changed = (c.rotations - b.rotations).abs().amax({0, 2, 3}) > 1e-4;  // [52]
  EXPECT_TRUE(changed[5].item<bool>());
  EXPECT_EQ(changed.sum().item<int64_t>(), 1);
  EXPECT_THROW(grow_per_joint(grown, o), Error);  // per-joint layers cannot be removed
  auto wider = target;
  wider.hidden = 32;
  EXPECT_THROW(grow_per_joint(shared, wider), Error);  // nor other options changed
  auto back = SkelFormerOptions::from_json(grown->options.to_json(), "test");
  EXPECT_TRUE(back.per_joint_head);
  EXPECT_TRUE(back.per_joint_ffn);
  // A fresh per-joint model starts at the mean pose (zero output layers), like the shared one.
  SkelFormer fresh(back, smplh_parents());
  fresh->eval();
  auto r = fresh->forward(kp, vis).rotations;
  EXPECT_TRUE(torch::allclose(r.slice(1, 1), fresh->mean_pose.slice(0, 1).expand({4, 51, 3, 3}), 1e-5, 1e-5));
}

TEST(Attention, MatchesLibTorchMultiheadAttention) {
  torch::manual_seed(3);
  const int64_t B = 3, Lq = 5, Lk = 7, E = 16, H = 4;
  MultiHeadAttention mine(E, H);
  torch::nn::MultiheadAttention ref(torch::nn::MultiheadAttentionOptions(E, H));
  {
    torch::NoGradGuard ng;
    ref->in_proj_weight.copy_(mine->in_proj_weight);
    ref->in_proj_bias.copy_(torch::randn({3 * E}));
    mine->in_proj_bias.copy_(ref->in_proj_bias);
    ref->out_proj->weight.copy_(mine->out_proj->weight);
    ref->out_proj->bias.copy_(torch::randn({E}));
    mine->out_proj->bias.copy_(ref->out_proj->bias);
  }
  auto q = torch::randn({B, Lq, E}), kv = torch::randn({B, Lk, E});
  auto mask = torch::rand({B, Lk}) < 0.3;
  mask.select(1, 0).fill_(false);  // at least one key per row
  auto out = mine->forward(q, kv, kv, mask);
  // LibTorch is sequence first: (L, B, E).
  auto ref_out = std::get<0>(ref->forward(q.transpose(0, 1), kv.transpose(0, 1), kv.transpose(0, 1), mask));
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{B, Lq, E}));
  EXPECT_TRUE(torch::allclose(out, ref_out.transpose(0, 1), 1e-5, 1e-5));
}

TEST(SkelFormer, ShapesRotationsAndMeanPoseAtInit) {
  torch::manual_seed(0);
  auto o = skelformer_preset("tiny");
  SkelFormer model(o, smplh_parents());
  auto kp = torch::randn({4, 65, 3});
  auto vis = torch::rand({4, 65}) > 0.2;
  auto out = model->forward(kp, vis);
  ASSERT_EQ(out.rotations.sizes(), (std::vector<int64_t>{4, 52, 3, 3}));
  ASSERT_EQ(out.betas.sizes(), (std::vector<int64_t>{4, 16}));
  // Zero-initialised heads: dTheta = I, so the output is the mean pose and betas are zero.
  auto mean = axis_angle_to_matrix(torch::randn({52, 3}) * 0.3);
  model->set_mean_pose(mean);
  out = model->forward(kp, vis);
  EXPECT_TRUE(torch::allclose(out.rotations, mean.expand({4, 52, 3, 3}), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(out.betas, torch::zeros({4, 16})));
}

TEST(SkelFormer, OccludedKeypointsDoNotMatterAndTranslationIsIgnored) {
  torch::manual_seed(1);
  SkelFormer model(skelformer_preset("tiny"), smplh_parents());
  {  // non-zero heads so the output depends on the input
    torch::NoGradGuard ng;
    model->pose_head->output->weight.normal_(0, 0.1);
    model->shape_head->output->weight.normal_(0, 0.1);
  }
  model->eval();
  auto kp = torch::randn({2, 65, 3});
  auto vis = torch::ones({2, 65}, torch::kBool);
  vis.slice(1, 10, 20).fill_(false);
  auto a = model->forward(kp, vis);
  auto kp2 = kp.clone();
  kp2.slice(1, 10, 20).fill_(1e3);              // garbage where occluded
  auto b = model->forward(kp2 + torch::tensor({0.5f, -2.0f, 3.0f}), vis);  // and shifted
  EXPECT_TRUE(torch::allclose(a.rotations, b.rotations, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(a.betas, b.betas, 1e-4, 1e-4));
  // Visible keypoints do matter.
  auto c = model->forward(kp + torch::randn_like(kp) * 0.2, vis);
  EXPECT_FALSE(torch::allclose(a.rotations, c.rotations, 1e-3, 1e-3));
  // All keypoints hidden: finite output, no NaN.
  auto d = model->forward(kp, torch::zeros({2, 65}, torch::kBool));
  EXPECT_TRUE(torch::isfinite(d.rotations).all().item<bool>());
}

TEST(SkelFormer, KinematicMaskBlocksFarJoints) {
  // With d = 1 and one decoder block, the pose of joint j depends on the memory only through its own query,
  // so perturbing the query embedding of joint 51 (right pinky... far from the left foot) leaves joint 10 alone.
  torch::manual_seed(2);
  auto o = skelformer_preset("tiny");
  o.kinematic_distance = 1;
  SkelFormer model(o, smplh_parents());
  {
    torch::NoGradGuard ng;
    model->pose_head->output->weight.normal_(0, 0.1);
  }
  model->eval();
  auto kp = torch::randn({1, 65, 3});
  auto vis = torch::ones({1, 65}, torch::kBool);
  auto a = model->forward(kp, vis).rotations;
  {
    torch::NoGradGuard ng;
    model->joint_query->weight[51].add_(1.0);
  }
  auto b = model->forward(kp, vis).rotations;
  EXPECT_TRUE(torch::allclose(a.select(1, 10), b.select(1, 10), 1e-6, 1e-6));
  EXPECT_FALSE(torch::allclose(a.select(1, 51), b.select(1, 51), 1e-4, 1e-4));
}

TEST(SkelFormerOptions, PresetsJsonAndErrors) {
  auto p = skelformer_preset("paper");
  EXPECT_EQ(p.hidden, 128);
  EXPECT_EQ(p.id_embedding, 64);
  auto back = SkelFormerOptions::from_json(p.to_json(), "test");
  EXPECT_EQ(back.to_json(), p.to_json());
  auto c = SkelFormerOptions::from_json(R"({"preset": "cpu", "kinematic_distance": "off", "hidden": 32})", "cfg");
  EXPECT_EQ(c.kinematic_distance, 0);
  EXPECT_EQ(c.hidden, 32);
  EXPECT_THROW(SkelFormerOptions::from_json(R"({"hiden": 3})", "cfg"), Error);
  EXPECT_THROW(SkelFormerOptions::from_json(R"({"hidden": 30, "heads": 4})", "cfg"), Error);
  EXPECT_THROW(skelformer_preset("huge"), Error);
}

}  // namespace
}  // namespace skelformer
