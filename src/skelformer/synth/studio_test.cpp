// The synthetic studio against the camera model: the rendered silhouette lies where the cameras project the
// vertices, the ring looks at its aim point, the scene frame of a built-in motion, the studio folder's
// contract, and the softmax regressor fit recovering a planted regressor.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/synth/regressor_fit.h"
#include "skelformer/synth/studio.h"
#include "skelformer/synth/studio_writer.h"

namespace fs = std::filesystem;

namespace skelformer {
namespace {

const BodyModel& body() {
  static const BodyModel b = load_body_model("default");
  return b;
}

struct Posed {
  at::Tensor joints, vertices;  // [F, J, 3], [F, V, 3]
};

Posed pose(const MotionSequence& m) {
  torch::NoGradGuard ng;
  auto o = forward_axis_angle(body(), m.poses.to(torch::kFloat), {}, m.trans.to(torch::kFloat));
  return {o.joints, o.vertices};
}

TEST(Studio, SilhouetteLiesWhereTheCameraProjectsTheVertices) {
  auto m = procedural_motion("walk", 8, 30);
  auto p = pose(m);
  auto scene = scene_frame(p.joints, p.vertices);
  StudioRig rig;
  rig.cameras = 3;
  rig.width = 320, rig.height_px = 240;
  auto cams = ring_cameras(rig, scene);
  // A little lens distortion on one camera: the silhouette must follow the distorted projection.
  cams[1].dist = {-0.15, 0.03, 0.0, 0.0};
  const at::Tensor v = p.vertices[5].to(torch::kDouble).contiguous();
  for (const auto& cam : cams) {
    auto r = render_camera_view({MeshView{v, body().faces, {}}}, cam);
    std::vector<double> px(2 * v.size(0));
    project_points(cam, v.data_ptr<double>(), v.size(0), px.data(), true);
    int64_t on = 0, inside = 0;
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    for (int64_t i = 0; i < v.size(0); ++i) {
      const double u = px[2 * i], w = px[2 * i + 1];
      umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, w), vmax = std::max(vmax, w);
      const int x = static_cast<int>(std::floor(u)), y = static_cast<int>(std::floor(w));
      if (x < 0 || y < 0 || x >= cam.width || y >= cam.height) continue;
      ++inside;
      // The vertex's pixel or a neighbour is covered (a vertex on the outline may fall just outside).
      bool covered = false;
      for (int dy = -1; dy <= 1 && !covered; ++dy)
        for (int dx = -1; dx <= 1 && !covered; ++dx) {
          const int xx = std::clamp(x + dx, 0, cam.width - 1), yy = std::clamp(y + dy, 0, cam.height - 1);
          covered = std::isfinite(r.depth[static_cast<size_t>(yy) * cam.width + xx]);
        }
      on += covered;
    }
    ASSERT_GT(inside, v.size(0) * 9 / 10) << cam.name << ": the body must be in view";
    EXPECT_GT(on, inside * 995 / 1000) << cam.name;
    // The silhouette's bounding box is the projected vertices' box.
    int x0 = cam.width, x1 = -1, y0 = cam.height, y1 = -1;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        if (std::isfinite(r.depth[static_cast<size_t>(y) * cam.width + x]))
          x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    EXPECT_NEAR(x0, umin, 1.5) << cam.name;
    EXPECT_NEAR(x1 + 1, umax, 1.5) << cam.name;
    EXPECT_NEAR(y0, vmin, 1.5) << cam.name;
    EXPECT_NEAR(y1 + 1, vmax, 1.5) << cam.name;
  }
}

TEST(Studio, RingCamerasLookAtTheAimPointFromTheRing) {
  SceneFrame scene;
  scene.up = Eigen::Vector3d::UnitZ();
  scene.center = Eigen::Vector3d(1.0, -2.0, 0.1);
  scene.floor = 0.1;
  StudioRig rig;
  rig.cameras = 5;
  auto cams = ring_cameras(rig, scene);
  ASSERT_EQ(cams.size(), 5u);
  EXPECT_EQ(cams[0].name, "cam01");
  EXPECT_EQ(cams[4].name, "cam05");
  const Eigen::Vector3d aim = scene.center + rig.aim_height * scene.up;
  for (const auto& c : cams) {
    const Eigen::Vector3d C = c.center();
    EXPECT_NEAR(C.z() - scene.center.z(), rig.height, 1e-9);
    EXPECT_NEAR(std::hypot(C.x() - scene.center.x(), C.y() - scene.center.y()), rig.distance, 1e-9);
    const Eigen::Vector2d px = c.project(aim);
    EXPECT_NEAR(px.x(), rig.width / 2.0, 1e-6);
    EXPECT_NEAR(px.y(), rig.height_px / 2.0, 1e-6);
    // World up appears as image up (smaller y).
    EXPECT_LT(c.project(aim + 0.5 * scene.up).y(), px.y());
  }
  rig.cameras = 0;
  EXPECT_THROW(ring_cameras(rig, scene), Error);
}

TEST(Studio, BuiltInMotionsStandOnTheFloorUpright) {
  for (const auto& name : procedural_motion_names()) {
    auto m = procedural_motion(name, 20, 30);
    ASSERT_EQ(m.poses.size(0), 20);
    ASSERT_EQ(m.poses.size(1), 156);
    auto p = pose(m);
    auto s = scene_frame(p.joints, p.vertices);
    EXPECT_EQ(s.up, Eigen::Vector3d::UnitY()) << name;
    EXPECT_NEAR(s.floor, p.vertices.select(2, 1).min().item<double>(), 1e-6) << name;
    EXPECT_NEAR(s.center.y(), s.floor, 1e-9) << name;
  }
  EXPECT_THROW(procedural_motion("moonwalk", 10, 30), Error);
}

TEST(Studio, PersonColoursDifferBetweenSeedsAndStayInRange) {
  auto a = person_colors(body(), 1), b = person_colors(body(), 2);
  ASSERT_EQ(a.size(0), body().num_vertices());
  EXPECT_GE(a.min().item<float>(), 0.0f);
  EXPECT_LE(a.max().item<float>(), 1.0f);
  EXPECT_FALSE(torch::equal(a, b));
  // Several distinct colours: skin, clothing, shoes, hair at least.
  auto distinct = std::get<0>(at::_unique(a.select(1, 0) * 1000 + a.select(1, 1) * 10 + a.select(1, 2)));
  EXPECT_GE(distinct.numel(), 4);
}

TEST(Studio, FolderHoldsCalibrationTruthAndImagesAndIsRenamedAtTheEnd) {
  const fs::path dir = fs::temp_directory_path() / "skelformer_studio_test";
  fs::remove_all(dir);
  StudioOptions o;
  o.rig.cameras = 2;
  o.rig.width = 160, o.rig.height_px = 120;
  auto m = procedural_motion("squat", 3, 30);
  auto out = write_studio(body(), m, o, dir.string());
  EXPECT_TRUE(fs::exists(dir / "calibration.toml"));
  EXPECT_TRUE(fs::exists(dir / "motion.npz"));
  EXPECT_TRUE(fs::exists(dir / "keypoints3d_wholebody65.npz"));
  EXPECT_TRUE(fs::exists(dir / "cam02" / "000002.png"));
  EXPECT_FALSE(fs::exists(dir.string() + ".partial"));
  EXPECT_GT(out.render_ms_per_image, 0.0);
  // The 2D truth is the 3D truth projected by the written cameras.
  Keypoints2DReadOptions ro;
  ro.layout = "wholebody65";
  auto k2 = read_keypoints2d({(dir / "keypoints2d_wholebody65.npz").string()}, ro);
  ASSERT_EQ(k2.cameras(), 2);
  ASSERT_EQ(k2.frames, 3);
  int64_t present = 0;
  for (int64_t k = 0; k < k2.num_keypoints; ++k) present += k2.at(1, 2, 0, k)[2] > 0;
  EXPECT_EQ(present, k2.num_keypoints);
  // An existing folder is never overwritten.
  EXPECT_THROW(write_studio(body(), m, o, dir.string()), Error);
  fs::remove_all(dir);
}

// Random vertices [N, V, 3] (times `scale`) and the targets [N, K, 3] that the regressor `planted` [K, V] gives.
std::pair<at::Tensor, at::Tensor> planted_pairs(const at::Tensor& planted, int64_t N, double scale = 1.0) {
  auto verts = torch::randn({N, planted.size(1), 3}) * scale;
  return {verts, torch::einsum("kv,nvd->nkd", {planted, verts})};
}

TEST(RegressorFit, RecoversAPlantedSoftmaxRegressor) {
  torch::manual_seed(3);
  const int64_t N = 400, V = 30, K = 4;
  // Planted: each keypoint mixes 3 vertices.
  auto planted = torch::zeros({K, V});
  for (int64_t k = 0; k < K; ++k) {
    planted[k][3 * k] = 0.6, planted[k][3 * k + 7] = 0.3, planted[k][3 * k + 13] = 0.1;
  }
  auto [verts, targets] = planted_pairs(planted, N);
  auto weight = torch::ones({N, K});
  weight[0][0] = 0;                 // a missing target
  targets[0][0] = torch::full({3}, NAN);  // ... whose value must not matter
  auto init = torch::full({K, V}, 1.0 / V);
  RegressorFitOptions o;
  o.iterations = 300;
  o.progress = false;
  o.outlier_m = 0;  // unit-scale synthetic data: no gate here (the next test covers it)
  auto fit = fit_keypoint_regressor(verts.slice(0, 0, 300), targets.slice(0, 0, 300), weight.slice(0, 0, 300), init, o);
  EXPECT_LT(fit.loss_after, 1e-3 * fit.loss_before);
  EXPECT_TRUE(torch::allclose(fit.matrix.sum(1), torch::ones({K}), 1e-5, 1e-5));
  EXPECT_LT((fit.matrix - planted).abs().max().item<float>(), 0.05f);
  // Pruned: a softmax row is dense, the fitted rows keep only the weights that matter.
  EXPECT_LE(fit.nonzeros, K * 8);
  EXPECT_EQ(fit.nonzeros, (fit.matrix > 0).sum().item<int64_t>());
  auto held = regressor_residuals(fit.matrix, verts.slice(0, 300), targets.slice(0, 300), weight.slice(0, 300));
  for (int64_t k = 0; k < K; ++k) {
    EXPECT_LT(held[k], 0.02) << k;
    EXPECT_GT(fit.vertices_used[k], 1.5) << k;
    EXPECT_LT(fit.vertices_used[k], 4.0) << k;
  }
  // A keypoint without any target keeps its initial row; no target at all is an error.
  auto none = weight.slice(0, 0, 300).clone();
  none.select(1, 2).zero_();
  auto part = fit_keypoint_regressor(verts.slice(0, 0, 300), targets.slice(0, 0, 300), none, init, o);
  EXPECT_TRUE(torch::allclose(part.matrix[2], init[2], 1e-6, 1e-6));
  EXPECT_TRUE(std::isnan(part.rms_after_m[2]));
  EXPECT_LT((part.matrix[1] - planted[1]).abs().max().item<float>(), 0.05f);
  EXPECT_THROW(fit_keypoint_regressor(verts.slice(0, 0, 300), targets.slice(0, 0, 300), torch::zeros({300, K}), init, o),
               Error);
}

TEST(RegressorFit, GrossTargetErrorsAreGatedOut) {
  torch::manual_seed(4);
  const int64_t N = 300, V = 30, K = 3;
  auto planted = torch::zeros({K, V});
  for (int64_t k = 0; k < K; ++k) planted[k][5 * k] = 0.7, planted[k][5 * k + 2] = 0.3;
  auto [verts, targets] = planted_pairs(planted, N, 0.3);
  // 5 % of the targets are gross errors, 5 m off.
  auto bad = torch::rand({N, K}) < 0.05;
  targets.select(2, 0).add_(bad.to(torch::kFloat) * 5.0);
  auto weight = torch::ones({N, K});
  auto init = torch::full({K, V}, 1.0 / V);
  RegressorFitOptions o;
  o.iterations = 300;
  o.progress = false;
  o.outlier_m = 2.0;
  auto fit = fit_keypoint_regressor(verts, targets, weight, init, o);
  EXPECT_LT((fit.matrix - planted).abs().max().item<float>(), 0.05f);
  const double share = bad.to(torch::kFloat).mean().item<double>();
  for (int64_t k = 0; k < K; ++k) EXPECT_NEAR(fit.outlier_share[k], share, 0.03) << k;
  // Without the gate the errors pull the fit away.
  o.outlier_m = 0;
  auto raw = fit_keypoint_regressor(verts, targets, weight, init, o);
  EXPECT_GT((raw.matrix - planted).abs().max().item<float>(), 0.05f);
}

TEST(RegressorFit, ALearnedRowIsKeptOnlyWhereItWinsOnValidationBodies) {
  torch::manual_seed(5);
  const int64_t N = 200, V = 20, K = 3;
  auto truth = torch::zeros({K, V});
  for (int64_t k = 0; k < K; ++k) truth[k][4 * k] = 0.5, truth[k][4 * k + 1] = 0.5;
  auto [verts, targets] = planted_pairs(truth, N, 0.2);
  auto weight = torch::ones({N, K});
  weight.select(1, 2).zero_();  // keypoint 2 has no validation target
  // Reference: right for keypoint 0 only; learned: right for keypoint 1 only; both wrong for 2.
  auto wrong = torch::zeros({K, V});
  for (int64_t k = 0; k < K; ++k) wrong[k][4 * k + 2] = 1.0;
  auto reference = wrong.clone(), learned = wrong.clone();
  reference[0].copy_(truth[0]);
  learned[1].copy_(truth[1]);
  learned[2].copy_(truth[2]);
  auto c = choose_rows(learned, reference, verts, targets, weight);
  EXPECT_EQ(c.learned, (std::vector<bool>{false, true, false}));
  EXPECT_TRUE(torch::equal(c.matrix[0], reference[0]));
  EXPECT_TRUE(torch::equal(c.matrix[1], learned[1]));
  EXPECT_TRUE(torch::equal(c.matrix[2], reference[2]));  // no target: the reference stays
  EXPECT_TRUE(std::isnan(c.learned_m[2]));
  EXPECT_LT(c.learned_m[1], 1e-6);
  // A margin larger than the gain keeps the reference.
  auto strict = choose_rows(learned, reference, verts, targets, weight, /*margin_m=*/10.0);
  EXPECT_EQ(strict.learned, (std::vector<bool>{false, false, false}));
  EXPECT_THROW(choose_rows(learned, reference.slice(0, 0, 2), verts, targets, weight), Error);
}

}  // namespace
}  // namespace skelformer
