#include "skelformer/ik/canonical_frame.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/body/family_skeleton.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

std::vector<int64_t> smplh_parents() { return family_parents(BodyFamily::kSMPLH); }

int index_of(const std::string& layout, const std::string& name) {
  const auto& l = get_layout(layout);
  for (int k = 0; k < l.size(); ++k)
    if (l.names[k] == name) return k;
  return -1;
}

TEST(CanonicalFrame, WeightsFollowKeypointNames) {
  auto w = canonical_frame_weights("wholebody65");
  ASSERT_EQ(w.size(0), 65);
  EXPECT_EQ(w[index_of("wholebody65", "left_hip")].item<float>(), 1.0f);
  EXPECT_EQ(w[index_of("wholebody65", "right_shoulder")].item<float>(), 1.0f);
  EXPECT_EQ(w[index_of("wholebody65", "nose")].item<float>(), 0.3f);
  EXPECT_EQ(w[index_of("wholebody65", "left_knee")].item<float>(), 0.05f);
  EXPECT_EQ(w[index_of("wholebody65", "left_index1")].item<float>(), 0.0f);
}

// Rotating and moving the template gives back that rotation and offset; occluding the limbs does not change it.
TEST(CanonicalFrame, RecoversARigidMotionOfTheTemplate) {
  torch::manual_seed(5);
  const int64_t B = 6, K = 65;
  auto tmpl = torch::randn({K, 3}, torch::kDouble) * 0.3;
  auto w = canonical_frame_weights("wholebody65");
  auto R = axis_angle_to_matrix(torch::randn({B, 3}, torch::kDouble));
  auto t = torch::randn({B, 1, 3}, torch::kDouble);
  auto p = torch::matmul(tmpl.unsqueeze(0), R.transpose(1, 2)) + t;  // p = R q + t
  auto vis = torch::rand({B, K}) > 0.3;
  for (const char* n : {"left_hip", "right_hip", "left_shoulder", "right_shoulder"})
    vis.select(1, index_of("wholebody65", n)).fill_(true);
  auto f = estimate_canonical_frame(p, vis, tmpl, w);
  EXPECT_LT(geodesic_distance(f.rotation, R).max().item<double>(), 1e-3);
  EXPECT_TRUE(torch::allclose(f.centre, t, 0, 1e-3));
}

TEST(CanonicalFrame, NoUsefulKeypointGivesAFiniteFrame) {
  auto tmpl = torch::randn({65, 3});
  auto p = torch::randn({2, 65, 3});
  auto f = estimate_canonical_frame(p, torch::zeros({2, 65}, torch::kBool), tmpl, canonical_frame_weights("wholebody65"));
  EXPECT_TRUE(torch::isfinite(f.rotation).all().item<bool>());
  EXPECT_TRUE(torch::allclose(f.rotation, torch::eye(3).expand({2, 3, 3}), 0, 1e-5));
  EXPECT_TRUE(torch::isfinite(f.centre).all().item<bool>());
}

// With the frame on, a rigid motion of the input moves only the predicted root: the network is equivariant.
TEST(CanonicalFrame, NetworkIsEquivariantToRigidMotions) {
  torch::manual_seed(11);
  auto o = skelformer_preset("tiny");
  SkelFormer model(o, smplh_parents());
  {
    torch::NoGradGuard ng;
    for (auto& p : model->parameters()) p.normal_(0, 0.2);
  }
  auto tmpl = torch::randn({65, 3}) * 0.3;
  model->set_canonical_frame(tmpl, canonical_frame_weights("wholebody65"));
  model->eval();
  torch::NoGradGuard ng;
  const int64_t B = 4;
  auto kp = tmpl.unsqueeze(0) + 0.05 * torch::randn({B, 65, 3});
  auto vis = torch::rand({B, 65}) > 0.2;
  auto R = axis_angle_to_matrix(torch::randn({B, 3}));
  auto moved = torch::matmul(kp, R.transpose(1, 2)) + torch::randn({B, 1, 3});
  auto a = model->forward(kp, vis), b = model->forward(moved, vis);
  EXPECT_TRUE(torch::allclose(a.rotations.slice(1, 1), b.rotations.slice(1, 1), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(torch::matmul(R, a.rotations.select(1, 0)), b.rotations.select(1, 0), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(a.betas, b.betas, 1e-4, 1e-4));
  // Without the frame the same motion changes the local rotations.
  o.canonical_frame = false;
  SkelFormer plain(o, smplh_parents());
  for (size_t i = 0; i < plain->parameters().size(); ++i) plain->parameters()[i].copy_(model->parameters()[i]);
  auto c = plain->forward(kp, vis), d = plain->forward(moved, vis);
  EXPECT_FALSE(torch::allclose(c.rotations.slice(1, 1), d.rotations.slice(1, 1), 1e-4, 1e-4));
}

}  // namespace
}  // namespace skelformer
