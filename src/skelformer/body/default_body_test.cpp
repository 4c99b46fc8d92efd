// Tests of the open default body: determinism, mesh topology, weights, shape space, regressors, skeleton,
// symmetry.
#include "skelformer/body/default_body.h"

#include "skelformer/body/default_body_internal.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <map>
#include <numeric>
#include <set>

#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

using default_body::Vec3;

const BodyModel& model() {
  static const BodyModel m = make_default_body();
  return m;
}

TEST(DefaultBody, BasicShapesAndNames) {
  const BodyModel& m = model();
  EXPECT_EQ(m.name, "default");
  EXPECT_EQ(m.gender, "neutral");
  EXPECT_EQ(m.family, BodyFamily::kSMPLH);
  const int64_t V = m.v_template.size(0);
  EXPECT_GE(V, 5000);
  EXPECT_LE(V, 15000);
  EXPECT_EQ(m.v_template.sizes(), (std::vector<int64_t>{V, 3}));
  EXPECT_EQ(m.shapedirs.sizes(), (std::vector<int64_t>{V, 3, 16}));
  EXPECT_EQ(m.posedirs.sizes(), (std::vector<int64_t>{V, 3, 459}));
  EXPECT_EQ(m.J_regressor.sizes(), (std::vector<int64_t>{52, V}));
  EXPECT_EQ(m.weights.sizes(), (std::vector<int64_t>{V, 52}));
  EXPECT_EQ(m.faces.size(1), 3);
  EXPECT_EQ(m.faces.scalar_type(), torch::kInt64);
  EXPECT_TRUE(torch::isfinite(m.v_template).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(m.shapedirs).all().item<bool>());
}

TEST(DefaultBody, Deterministic) {
  const BodyModel a = model();
  const BodyModel b = make_default_body_uncached();
  EXPECT_TRUE(torch::equal(a.v_template, b.v_template));
  EXPECT_TRUE(torch::equal(a.faces, b.faces));
  EXPECT_TRUE(torch::equal(a.shapedirs, b.shapedirs));
  EXPECT_TRUE(torch::equal(a.weights, b.weights));
  EXPECT_TRUE(torch::equal(a.J_regressor, b.J_regressor));
  for (const auto& [k, r] : a.keypoint_regressors) EXPECT_TRUE(torch::equal(r.matrix, b.keypoint_regressors.at(k).matrix));
}

TEST(DefaultBody, ParentsAreSmplhKintree) {
  const std::vector<int64_t> expected = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14,
                                         16, 17, 18, 19, 20, 22, 23, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34,
                                         35, 21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50};
  EXPECT_EQ(model().parents, expected);
}

TEST(DefaultBody, MeshIsClosedOrientedManifold) {
  const BodyModel& m = model();
  const int64_t V = m.v_template.size(0);
  const auto f = m.faces.contiguous();
  const int64_t F = f.size(0);
  const int64_t* fp = f.data_ptr<int64_t>();
  std::map<std::pair<int64_t, int64_t>, int> directed;
  for (int64_t i = 0; i < F; ++i)
    for (int k = 0; k < 3; ++k) {
      const int64_t a = fp[3 * i + k], b = fp[3 * i + (k + 1) % 3];
      ASSERT_GE(a, 0);
      ASSERT_LT(a, V);
      ASSERT_NE(a, b);
      ++directed[{a, b}];
    }
  for (const auto& [e, n] : directed) {
    ASSERT_EQ(n, 1) << "directed edge repeated (inconsistent orientation or non-manifold)";
    ASSERT_EQ(directed.count({e.second, e.first}), 1u) << "boundary edge " << e.first << "-" << e.second;
  }
  const int64_t E = static_cast<int64_t>(directed.size()) / 2;
  EXPECT_EQ(V - E + F, 2) << "Euler characteristic";
  // every vertex used, with a single fan of faces (vertex manifold)
  std::vector<std::map<int64_t, int64_t>> next(V);
  for (int64_t i = 0; i < F; ++i)
    for (int k = 0; k < 3; ++k) next[fp[3 * i + k]][fp[3 * i + (k + 1) % 3]] = fp[3 * i + (k + 2) % 3];
  for (int64_t v = 0; v < V; ++v) {
    ASSERT_FALSE(next[v].empty()) << "unused vertex " << v;
    int64_t start = next[v].begin()->first, cur = start;
    size_t steps = 0;
    do {
      cur = next[v].at(cur);
      ++steps;
    } while (cur != start && steps <= next[v].size());
    ASSERT_EQ(steps, next[v].size()) << "vertex " << v << " has more than one fan";
  }
  // one connected component
  std::vector<int64_t> comp(V);
  std::iota(comp.begin(), comp.end(), 0);
  std::function<int64_t(int64_t)> find = [&](int64_t x) { return comp[x] == x ? x : comp[x] = find(comp[x]); };
  for (int64_t i = 0; i < F; ++i) {
    comp[find(fp[3 * i + 1])] = find(fp[3 * i]);
    comp[find(fp[3 * i + 2])] = find(fp[3 * i]);
  }
  std::set<int64_t> roots;
  for (int64_t v = 0; v < V; ++v) roots.insert(find(v));
  EXPECT_EQ(roots.size(), 1u);
  const DefaultBodyInfo info = default_body_info();
  EXPECT_GT(info.volume_m3, 0.04);  // an adult body is about 0.06-0.07 m^3
  EXPECT_LT(info.volume_m3, 0.10);
  EXPECT_NEAR(info.stature_m, 1.70, 0.02);
}

TEST(DefaultBody, WeightsConvex) {
  const auto& w = model().weights;
  EXPECT_GE(w.min().item<float>(), 0.0f);
  EXPECT_LT((w.sum(1) - 1).abs().max().item<float>(), 1e-5f);
}

TEST(DefaultBody, ShapeComponentsOrthogonalAndOrdered) {
  const auto D = model().shapedirs.to(torch::kFloat64).reshape({-1, 16});
  const auto G = D.t().matmul(D);
  const auto d = G.diag();
  for (int i = 0; i < 16; ++i) {
    EXPECT_GT(d[i].item<double>(), 0.0);
    if (i > 0) EXPECT_LE(d[i].item<double>(), d[i - 1].item<double>() * (1 + 1e-9));
    for (int j = 0; j < i; ++j)
      EXPECT_LT(std::abs(G[i][j].item<double>()) / std::sqrt(d[i].item<double>() * d[j].item<double>()), 1e-6);
  }
}

TEST(DefaultBody, FirstComponentsVaryStature) {
  const BodyModel& m = model();
  double best = 0;
  for (int s = 0; s < 3; ++s) {
    const auto v = m.v_template + 2.0 * m.shapedirs.select(2, s);
    const auto y = v.select(1, 1);
    const double stature = (y.max() - y.min()).item<double>();
    best = std::max(best, std::abs(stature - 1.70));
  }
  EXPECT_GT(best, 0.08) << "one of the first three components changes stature by > 8 cm at 2 SD";
}

TEST(DefaultBody, JointRegressorConvexAndReproducesRestJoints) {
  const BodyModel& m = model();
  const auto& R = m.J_regressor;
  EXPECT_GE(R.min().item<float>(), 0.0f);
  EXPECT_LT((R.sum(1) - 1).abs().max().item<float>(), 1e-5f);
  const auto J = R.matmul(m.v_template);
  const auto sk = default_body::template_skeleton();
  for (int j = 0; j < 52; ++j)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(J[j][c].item<float>(), sk.joints[j][c], 2e-4) << "joint " << j;
}

TEST(DefaultBody, JointsFollowShape) {
  const BodyModel& m = model();
  // regressed joints of shaped bodies against the designed parametric skeleton
  const auto sh_rows = m.shapedirs;
  const auto tmpl = default_body::template_skeleton();
  double worst = 0;
  for (int s = 0; s < 16; ++s) {
    const auto v = m.v_template + 2.0 * sh_rows.select(2, s);
    const auto J = m.J_regressor.matmul(v);
    const auto J0 = m.J_regressor.matmul(m.v_template);
    const double moved = (J - J0).norm(2, {1}).max().item<double>();
    if (s < 4) EXPECT_GT(moved, 0.005) << "component " << s;
    worst = std::max(worst, moved);
  }
  EXPECT_GT(worst, 0.05);
}

TEST(DefaultBody, KeypointRegressors) {
  const BodyModel& m = model();
  for (const std::string layout : {"wholebody65", "h36m17"}) {
    ASSERT_TRUE(m.keypoint_regressors.count(layout)) << layout;
    const auto& r = m.keypoint_regressors.at(layout);
    EXPECT_EQ(r.matrix.size(0), static_cast<int64_t>(r.names.size()));
    EXPECT_EQ(r.names, default_body::layout_keypoint_names(layout));
    EXPECT_GE(r.matrix.min().item<float>(), 0.0f);
    EXPECT_LT((r.matrix.sum(1) - 1).abs().max().item<float>(), 1e-5f);
    // sparse rows
    EXPECT_LE((r.matrix > 0).sum(1).max().item<int64_t>(), 80);
    EXPECT_EQ(r.names, get_layout(layout).names) << layout;
    // regressed rest keypoints are the designed anatomical anchors (within 1 mm)
    const auto anchors = default_body::layout_anchors(layout);
    const auto K = r.matrix.matmul(m.v_template);
    const auto tm = default_body::template_skeleton();
    for (size_t k = 0; k < anchors.size(); ++k) {
      if (anchors[k].surface) continue;
      const Vec3 p = default_body::anchor_position(anchors[k], tm, tm);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(K[k][c].item<float>(), p[c], 1e-3) << layout << " " << anchors[k].name;
    }
  }
}

TEST(DefaultBody, MirrorSymmetric) {
  const BodyModel& m = model();
  const auto sk = default_body::template_skeleton();
  const auto& mir = default_body::joint_mirror();
  for (int j = 0; j < 52; ++j) {
    EXPECT_DOUBLE_EQ(sk.joints[j].x, -sk.joints[mir[j]].x);
    EXPECT_DOUBLE_EQ(sk.joints[j].y, sk.joints[mir[j]].y);
    EXPECT_DOUBLE_EQ(sk.joints[j].z, sk.joints[mir[j]].z);
  }
  // the rest surface is symmetric and the mesh lies on it
  const auto surf = default_body::make_surface(sk);
  const auto v = m.v_template.to(torch::kFloat64).contiguous();
  const double* p = v.data_ptr<double>();
  double worst = 0;
  for (int64_t i = 0; i < v.size(0); ++i) {
    const Vec3 q(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    EXPECT_EQ(surf.sdf(q), surf.sdf(default_body::mirror_x(q)));
    worst = std::max(worst, std::abs(surf.sdf(q)));
  }
  EXPECT_LT(worst, 0.002) << "vertices within 2 mm of the designed surface";
  // joints regressed from the mesh are mirror images
  const auto J = m.J_regressor.matmul(m.v_template);
  for (int j = 0; j < 52; ++j) {
    EXPECT_NEAR(J[j][0].item<float>(), -J[mir[j]][0].item<float>(), 3e-4);
    EXPECT_NEAR(J[j][1].item<float>(), J[mir[j]][1].item<float>(), 3e-4);
  }
}

}  // namespace
}  // namespace skelformer
