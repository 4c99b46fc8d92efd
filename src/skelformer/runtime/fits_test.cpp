// Tests of runtime/keypoint_body.h and runtime/fits.h against the LibTorch code they replace (fit/body_subset.h,
// fit/sequence_fit.h, fit/pose_refine.h, geometry/rotation.h) on the default body: random network-like poses and
// shapes, keypoints with noise, missing keypoints (weight 0, any value), outliers, frames with too few keypoints;
// a copy of the body with random pose correctives; thread-count independence (and the whole solve's independence of the
// heap's state); input errors.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <torch/torch.h>

#include "skelformer/body/body_model.h"
#include "skelformer/core/check.h"
#include "skelformer/fit/body_subset.h"
#include "skelformer/fit/pose_refine.h"
#include "skelformer/fit/sequence_fit.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/io/default_body_cache.h"
#include "skelformer/runtime/fits.h"
#include "skelformer/runtime/solver.h"
#include "skelformer/runtime/weights_file.h"

namespace skelformer {
namespace {

namespace rt = runtime;

std::vector<float> floats(const at::Tensor& t) {
  auto c = t.to(torch::kCPU, torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

at::Tensor tensor(const std::vector<float>& v, at::IntArrayRef sizes) {
  return torch::from_blob(const_cast<float*>(v.data()), sizes, torch::kFloat).clone();
}

const float* data(const at::Tensor& t) {
  SF_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat);
  return t.data_ptr<float>();
}

// The body's arrays as BodyArrays (posedirs left empty without pose correctives).
BodyArrays arrays_of(const BodyModel& m) {
  BodyArrays b;
  b.name = m.name;
  b.gender = m.gender;
  b.family = family_name(m.family);
  b.V = m.num_vertices();
  b.J = m.num_joints();
  b.S = m.num_betas();
  b.P = 9 * (b.J - 1);
  b.v_template = floats(m.v_template);
  b.shapedirs = floats(m.shapedirs);
  if (m.has_pose_correctives()) b.posedirs = floats(m.posedirs);
  b.J_regressor = floats(m.J_regressor);
  b.weights = floats(m.weights);
  auto faces = m.faces.to(torch::kLong).contiguous();
  b.faces.assign(faces.data_ptr<int64_t>(), faces.data_ptr<int64_t>() + faces.numel());
  b.parents = m.parents;
  for (const auto& [name, r] : m.keypoint_regressors) b.keypoint_regressors[name] = {r.names, floats(r.matrix)};
  return b;
}

const BodyModel& body() {
  static const BodyModel b = load_default_body_cached();
  return b;
}
const BodySubset& subset() {
  static const BodySubset s(body(), "wholebody65", 1);
  return s;
}
const rt::KeypointBody& kbody() {
  static const rt::KeypointBody k(arrays_of(body()), "wholebody65");
  return k;
}

// The default body with random pose correctives (a few mm per unit of rotation change), torch and plain.
const BodyModel& corrective_body() {
  static const BodyModel b = [] {
    torch::manual_seed(99);
    BodyModel m = body();
    m.posedirs = 3e-3 * torch::randn(m.posedirs.sizes());
    return m;
  }();
  return b;
}

double max_diff(const at::Tensor& a, const std::vector<float>& b) {
  SF_CHECK(static_cast<int64_t>(b.size()) == a.numel());
  return (a.to(torch::kFloat) - tensor(b, a.sizes())).abs().max().item<double>();
}

// Local rotations [F, 52, 3, 3]: every joint turned by a random rotation of ~`angle` rad per axis, the root anywhere.
at::Tensor random_rotations(int64_t F, double angle) {
  auto R = axis_angle_to_matrix(torch::randn({F, 52, 3}) * angle);
  R.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({F, 3}) * 1.5));
  return R.contiguous();
}

struct Scene {
  at::Tensor truth, net, betas, keypoints, weight;  // [F, J, 3, 3] x2, [16], [F, K, 3], [F, K]
};

// Keypoints of random poses and one random shape with a translation per frame, noise, 10 % missing keypoints
// (weight 0, value 1e3), an outlier every 7th frame, frame 1 with 4 keypoints (< min_keypoints), frame 2 with none;
// `net` is a network-like answer: the truth off by ~0.1 rad per joint.
Scene scene(const BodySubset& sub, int64_t F, uint64_t seed, double noise) {
  torch::manual_seed(seed);
  torch::NoGradGuard ng;
  Scene s;
  s.truth = random_rotations(F, 0.3);
  s.betas = torch::randn({16});
  auto kp = sub.forward_one_shape(s.truth, s.betas, sub.keypoint_skinning(s.betas)).keypoints +
            torch::randn({F, 1, 3});
  kp = kp + noise * torch::randn_like(kp);
  s.weight = 0.3 + 0.7 * torch::rand({F, 65});
  s.weight.masked_fill_(torch::rand({F, 65}) < 0.1, 0.0);
  s.weight[1].slice(0, 4).zero_();
  s.weight[2].zero_();
  kp.masked_fill_((s.weight == 0).unsqueeze(-1), 1e3);
  for (int64_t f = 0; f < F; f += 7) kp[f][(f * 13) % 65] += torch::tensor({0.4f, -0.3f, 0.2f});
  s.keypoints = kp.contiguous();
  s.net = torch::matmul(axis_angle_to_matrix(torch::randn({F, 52, 3}) * 0.06), s.truth).contiguous();
  return s;
}

TEST(KeypointBody, MatchesTheTorchSubset) {
  torch::manual_seed(1);
  const int64_t F = 64;
  auto R = random_rotations(F, 0.4);
  auto betas = torch::randn({16});
  const auto& kb = kbody();
  EXPECT_EQ(kb.num_joints(), 52);
  EXPECT_EQ(kb.num_keypoints(), 65);
  EXPECT_EQ(kb.num_betas(), 16);
  EXPECT_FALSE(kb.has_pose_correctives());
  auto ts = subset().keypoint_skinning(betas);
  auto skin = kb.skinning(floats(betas));
  EXPECT_LT(max_diff(ts.rest_joints, skin.rest_joints), 1e-6);
  EXPECT_LT(max_diff(ts.rest_joints, kb.rest_joints(floats(betas))), 1e-6);
  EXPECT_LT(max_diff(ts.parts, skin.parts), 1e-6);
  EXPECT_LT(max_diff(ts.amount, skin.amount), 1e-6);
  auto out = subset().forward_one_shape(R, betas, ts);
  std::vector<float> joints(F * 52 * 3), keypoints(F * 65 * 3);
  kb.pose(F, data(R), skin, joints.data(), keypoints.data());
  EXPECT_LT(max_diff(out.joints, joints), 1e-5);
  EXPECT_LT(max_diff(out.keypoints, keypoints), 1e-5);
  // Fewer betas are zero-padded.
  auto few = kb.skinning({0.5f, -1.0f});
  EXPECT_LT(max_diff(subset().keypoint_skinning(torch::tensor({0.5f, -1.0f})).parts, few.parts), 1e-6);
}

TEST(KeypointBody, PoseCorrectivesFollowTheTorchForward) {
  torch::manual_seed(2);
  const BodySubset sub(corrective_body(), "wholebody65", 1);
  const rt::KeypointBody kb(arrays_of(corrective_body()), "wholebody65");
  ASSERT_TRUE(kb.has_pose_correctives());
  const int64_t F = 32;
  auto R = random_rotations(F, 0.4);
  auto betas = torch::randn({16});
  auto out = sub.forward_one_shape(R, betas, sub.keypoint_skinning(betas));
  std::vector<float> joints(F * 52 * 3), keypoints(F * 65 * 3), plain(F * 65 * 3);
  kb.pose(F, data(R), kb.skinning(floats(betas)), joints.data(), keypoints.data());
  EXPECT_LT(max_diff(out.joints, joints), 1e-5);
  EXPECT_LT(max_diff(out.keypoints, keypoints), 1e-5);
  // The correctives matter here: the body without them is centimetres away.
  kbody().pose(F, data(R), kbody().skinning(floats(betas)), nullptr, plain.data());
  EXPECT_GT(max_diff(out.keypoints, plain), 1e-2);
}

TEST(KeypointBody, ShapeJacobianIsTheKeypointsChangePerBeta) {
  torch::manual_seed(3);
  auto R = random_rotations(1, 0.4);
  const auto& kb = kbody();
  std::vector<rt::Mat3> local(52);
  for (int j = 0; j < 52; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) local[j](r, c) = R[0][j][r][c].item<float>();
  auto frame = kb.make_frame();
  std::vector<double> A(65 * 3 * 16);
  kb.pose_frame(local.data(), kb.skinning({}), frame);
  kb.keypoint_shape_jacobian(frame, 16, A.data());
  auto k0 = frame.keypoints;
  double worst = 0, largest = 0;
  for (int s = 0; s < 16; ++s) {
    std::vector<float> e(16, 0.0f);
    e[s] = 1.0f;
    kb.pose_frame(local.data(), kb.skinning(e), frame);
    for (int k = 0; k < 65; ++k)
      for (int c = 0; c < 3; ++c) {
        const double d = frame.keypoints[k][c] - k0[k][c];
        worst = std::max(worst, std::abs(d - A[(k * 3 + c) * 16 + s]));
        largest = std::max(largest, std::abs(d));
      }
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(largest, 1e-2);
}

TEST(KeypointBody, BadInputIsAnError) {
  auto arrays = arrays_of(body());
  try {
    rt::KeypointBody kb(arrays, "coco133");
    FAIL() << "no error for an unknown layout";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("coco133"), std::string::npos) << m;
    EXPECT_NE(m.find("wholebody65"), std::string::npos) << m;
    EXPECT_NE(m.find("h36m17"), std::string::npos) << m;
  }
  EXPECT_THROW(kbody().skinning(std::vector<float>(17, 0.0f)), Error);
  arrays.weights.pop_back();
  EXPECT_THROW(rt::KeypointBody(arrays, "wholebody65"), Error);
}

TEST(Fits, RotationHelpersMatchTheGeometryModule) {
  torch::manual_seed(4);
  // Angles from 1e-5 rad (the series) to just below pi.
  auto dir = torch::randn({400, 3}, torch::kDouble);
  dir = dir / dir.norm(2, -1, true);
  auto aa = dir * torch::cat({torch::logspace(-5, 0, 200, 10, torch::kDouble),
                              torch::linspace(1.0, 3.14, 200, torch::kDouble)}).unsqueeze(1);
  auto R = axis_angle_to_matrix(aa), back = matrix_to_axis_angle(R);
  auto M = torch::randn({100, 3, 3}, torch::kDouble);  // det < 0 for about half
  auto P = svd_orthogonalize(M);
  double e_exp = 0, e_log = 0, e_proj = 0;
  for (int i = 0; i < 400; ++i) {
    rt::Vec3 a(aa[i][0].item<double>(), aa[i][1].item<double>(), aa[i][2].item<double>());
    const rt::Mat3 Ri = rt::axis_angle_to_matrix(a);
    const rt::Vec3 li = rt::matrix_to_axis_angle(Ri);
    for (int r = 0; r < 3; ++r) {
      e_log = std::max(e_log, std::abs(li[r] - back[i][r].item<double>()));
      for (int c = 0; c < 3; ++c) e_exp = std::max(e_exp, std::abs(Ri(r, c) - R[i][r][c].item<double>()));
    }
  }
  for (int i = 0; i < 100; ++i) {
    rt::Mat3 m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = M[i][r][c].item<double>();
    const rt::Mat3 p = rt::nearest_rotation(m);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) e_proj = std::max(e_proj, std::abs(p(r, c) - P[i][r][c].item<double>()));
  }
  EXPECT_LT(e_exp, 1e-12);
  EXPECT_LT(e_log, 1e-9);
  EXPECT_LT(e_proj, 1e-9);
}

TEST(Fits, RootFitMatchesTorch) {
  const int64_t F = 300;
  auto s = scene(subset(), F, 5, 0.01);
  auto betas = (s.betas + 0.3 * torch::randn({16})).contiguous();
  for (bool rotate : {true, false}) {
    RootFitOptions o;
    o.rotate = rotate;
    rt::RootFitOptions p;
    p.rotate = rotate;
    auto want = fit_root(subset(), s.net, betas, s.keypoints, s.weight, o);
    auto got = rt::fit_root(kbody(), F, data(s.net), floats(betas), data(s.keypoints), data(s.weight), p);
    EXPECT_LT(max_diff(want.root, got.root), 1e-5) << rotate;
    EXPECT_LT(max_diff(want.trans, got.trans), 1e-5) << rotate;
    // Frames 1 and 2 (too few keypoints) keep the network's root; the others turn (when rotating).
    EXPECT_LT(max_diff(s.net.select(1, 0).slice(0, 1, 3), {got.root.begin() + 9, got.root.begin() + 27}), 1e-7);
    EXPECT_EQ(max_diff(s.net.select(1, 0).slice(0, 3, 4), {got.root.begin() + 27, got.root.begin() + 36}) > 1e-3,
              rotate);
  }
}

// The shape fit's objective without reweighting, in double: sum_f,k w |kp(R_f, b) + t_f - y|^2 over frames `sel`
// with each frame's best translation, plus prior |b - init|^2.
double shape_energy(const Scene& s, const at::Tensor& sel, const std::vector<float>& b, const at::Tensor& init,
                    double prior) {
  const int64_t n = sel.size(0);
  auto R = s.truth.index_select(0, sel).contiguous();
  auto y = s.keypoints.index_select(0, sel).to(torch::kDouble);
  auto w = s.weight.index_select(0, sel).to(torch::kDouble).unsqueeze(-1);
  std::vector<float> kp(n * 65 * 3);
  kbody().pose(n, data(R), kbody().skinning(b), nullptr, kp.data());
  auto d = y - tensor(kp, {n, 65, 3}).to(torch::kDouble);
  d = d - (d * w).sum(1, true) / w.sum(1, true).clamp_min(1e-12);
  auto db = tensor(b, {16}).to(torch::kDouble) - init.to(torch::kDouble);
  return (d * d * w).sum().item<double>() + prior * (db * db).sum().item<double>();
}

TEST(Fits, ShapeFitMatchesTorch) {
  const int64_t F = 600;  // more than max_frames: 256 evenly spaced frames
  auto s = scene(subset(), F, 6, 0.01);
  auto init = (s.betas + 0.5 * torch::randn({16})).contiguous();
  auto want = fit_sequence_betas(subset(), s.truth, s.keypoints, s.weight, init, ShapeFitOptions{});
  auto got = rt::fit_sequence_betas(kbody(), F, data(s.truth), data(s.keypoints), data(s.weight), floats(init), {});
  EXPECT_LT(max_diff(want, got), 1e-3);
  EXPECT_GT((want - init).abs().max().item<double>(), 0.1);  // the fit moved the shape
  // With a weak prior the torch fit's float32 keypoint differences (its A = kp(e_i) - kp(0)) leave ~1e-3 of
  // rounding in the betas; the plain fit (A exact, in double) reaches the lower objective.
  ShapeFitOptions o;
  rt::ShapeFitOptions p;
  o.prior = p.prior = 1e-4;
  o.reweightings = p.reweightings = 0;
  want = fit_sequence_betas(subset(), s.truth, s.keypoints, s.weight, init, o);
  got = rt::fit_sequence_betas(kbody(), F, data(s.truth), data(s.keypoints), data(s.weight), floats(init), p);
  EXPECT_LT(max_diff(want, got), 5e-3);
  auto sel = torch::linspace(0, F - 1, 256, torch::kDouble).round().to(torch::kLong);
  const double e_want = shape_energy(s, sel, floats(want), init, 1e-4), e_got = shape_energy(s, sel, got, init, 1e-4);
  EXPECT_LE(e_got, e_want * (1 + 1e-12)) << e_got << " vs " << e_want;
  // Fewer betas; all the frames when F < max_frames.
  want = fit_sequence_betas(subset(), s.truth.slice(0, 0, 50), s.keypoints.slice(0, 0, 50),
                                 s.weight.slice(0, 0, 50), init.slice(0, 0, 10), ShapeFitOptions{});
  got = rt::fit_sequence_betas(kbody(), 50, data(s.truth), data(s.keypoints), data(s.weight),
                                    floats(init.slice(0, 0, 10)), rt::ShapeFitOptions{});
  EXPECT_LT(max_diff(want, got), 1e-3);
  // No weighted keypoint: the initial shape, exactly.
  auto none = torch::zeros({F, 65});
  EXPECT_EQ(rt::fit_sequence_betas(kbody(), F, data(s.truth), data(s.keypoints), data(none), floats(init), {}),
            floats(init));
}

void expect_refine_matches(const BodySubset& sub, const rt::KeypointBody& kb, const Scene& s,
                           const PoseRefineOptions& o, const rt::PoseRefineOptions& p, const char* what) {
  const int64_t F = s.net.size(0);
  auto want = refine_pose(sub, s.net, s.betas, s.keypoints, s.weight, o);
  auto got = rt::refine_pose(kb, F, data(s.net), floats(s.betas), data(s.keypoints), data(s.weight), p);
  EXPECT_LT(max_diff(want.rotations, got.rotations), 1e-4) << what;
  EXPECT_LT(max_diff(want.trans, got.trans), 1e-5) << what;
  EXPECT_LT(max_diff(want.keypoints, got.keypoints), 1e-5) << what;
  EXPECT_NEAR(got.noise_m, want.noise_m, 1e-6) << what;
  EXPECT_NEAR(got.prior, want.prior, 1e-4 * want.prior) << what;
  // The refinement did something: the rotations moved.
  EXPECT_GT(max_diff(s.net, got.rotations), 1e-2) << what;
}

TEST(Fits, PoseRefinementMatchesTorch) {
  auto s = scene(subset(), 300, 7, 0.01);
  expect_refine_matches(subset(), kbody(), s, PoseRefineOptions{}, rt::PoseRefineOptions{}, "adaptive, 22 joints");
  PoseRefineOptions o;
  rt::PoseRefineOptions p;
  o.adaptive_prior = p.adaptive_prior = false;
  o.prior = p.prior = 0.02;
  o.joints = p.joints = 52;
  o.iterations = p.iterations = 3;
  expect_refine_matches(subset(), kbody(), scene(subset(), 64, 12, 0.01), o, p, "fixed prior, 52 joints");
}

TEST(Fits, PoseCorrectivesBodyMatchesTorch) {
  const BodySubset sub(corrective_body(), "wholebody65", 1);
  const rt::KeypointBody kb(arrays_of(corrective_body()), "wholebody65");
  auto s = scene(sub, 64, 8, 0.01);
  auto root = fit_root(sub, s.net, s.betas, s.keypoints, s.weight, RootFitOptions{});
  auto got = rt::fit_root(kb, 64, data(s.net), floats(s.betas), data(s.keypoints), data(s.weight), {});
  EXPECT_LT(max_diff(root.root, got.root), 1e-5);
  EXPECT_LT(max_diff(root.trans, got.trans), 1e-5);
  auto b = fit_sequence_betas(sub, s.truth, s.keypoints, s.weight, torch::zeros({16}), ShapeFitOptions{});
  EXPECT_LT(max_diff(b, rt::fit_sequence_betas(kb, 64, data(s.truth), data(s.keypoints), data(s.weight),
                                               std::vector<float>(16, 0.0f), {})),
            1e-3);
  expect_refine_matches(sub, kb, s, PoseRefineOptions{}, rt::PoseRefineOptions{}, "pose correctives");
}

TEST(Fits, ResultsDoNotDependOnTheThreadCount) {
  const int64_t F = 200;
  auto s = scene(subset(), F, 9, 0.02);
  auto b = floats(s.betas);
  auto run = [&](int threads) {
    omp_set_num_threads(threads);
    auto root = rt::fit_root(kbody(), F, data(s.net), b, data(s.keypoints), data(s.weight), {});
    auto shape = rt::fit_sequence_betas(kbody(), F, data(s.net), data(s.keypoints), data(s.weight), b, {});
    auto refined = rt::refine_pose(kbody(), F, data(s.net), b, data(s.keypoints), data(s.weight), {});
    return std::make_tuple(root.root, root.trans, shape, refined.rotations, refined.trans, refined.keypoints,
                           refined.prior);
  };
  const int before = omp_get_max_threads();
  auto one = run(1), three = run(3);
  omp_set_num_threads(before);
  EXPECT_TRUE(one == three);
}

TEST(Fits, PoseRefinementInPlaceGivesTheSameAnswer) {
  const int64_t F = 60;
  auto s = scene(subset(), F, 13, 0.02);
  auto b = floats(s.betas);
  const auto copy = rt::refine_pose(kbody(), F, data(s.net), b, data(s.keypoints), data(s.weight), {});
  std::vector<float> rotations = floats(s.net);
  const auto in_place =
      rt::refine_pose_in_place(kbody(), F, rotations.data(), b, data(s.keypoints), data(s.weight), {});
  EXPECT_TRUE(in_place.rotations.empty());
  EXPECT_TRUE(rotations == copy.rotations);
  EXPECT_TRUE(in_place.trans == copy.trans);
  EXPECT_TRUE(in_place.keypoints == copy.keypoints);
  EXPECT_EQ(in_place.prior, copy.prior);
  EXPECT_EQ(in_place.noise_m, copy.noise_m);
}

// The whole solve gives the same bits whatever the heap looked like when the solver was built and whatever the
// thread count: Eigen's vectorised kernels split a sum at the first aligned element, so storage of unknown
// alignment (the weights once were) made the last bits depend on, say, the length of the output path.
TEST(Solver, AnswersDoNotDependOnTheHeapOrTheThreadCount) {
  const int64_t F = 40;
  auto s = scene(subset(), F, 12, 0.02);
  const std::string path = std::string(SKELFORMER_SOURCE_DIR) + "/weights/" + kDefaultWeightsFile;
  const WeightsFile weights = read_weights_file(path);
  const BodyArrays arrays = arrays_of(body());
  auto solve = [&](int heap_shift, int threads) {
    std::vector<std::unique_ptr<char[]>> shift;  // blocks of odd sizes held while the solver is built and runs
    for (int i = 0; i < heap_shift; ++i) shift.emplace_back(new char[8 * i + 24]);
    const rt::Solver solver(weights, arrays, path);
    omp_set_num_threads(threads);
    return solver.solve(floats(s.keypoints), floats(s.weight), 65, "wholebody65", SolveSettings{});
  };
  const int before = omp_get_max_threads();
  const rt::SolveOutput ref = solve(0, 2);
  for (int shift = 1; shift <= 6; ++shift) {
    const rt::SolveOutput r = solve(shift, shift % 2 ? 1 : 3);
    EXPECT_TRUE(r.poses == ref.poses) << "heap shift " << shift;
    EXPECT_TRUE(r.shape == ref.shape) << "heap shift " << shift;
    EXPECT_TRUE(r.trans == ref.trans) << "heap shift " << shift;
    EXPECT_EQ(std::memcmp(r.keypoint_error.data(), ref.keypoint_error.data(), F * sizeof(float)), 0)  // NaN: none
        << "heap shift " << shift;
  }
  omp_set_num_threads(before);
}

TEST(Fits, BadInputIsAnError) {
  auto s = scene(subset(), 4, 10, 0.0);
  auto b = floats(s.betas);
  const float *R = data(s.net), *kp = data(s.keypoints), *w = data(s.weight);
  rt::ShapeFitOptions so;
  so.prior = 0;
  EXPECT_THROW(rt::fit_sequence_betas(kbody(), 4, R, kp, w, b, so), Error);
  EXPECT_THROW(rt::fit_sequence_betas(kbody(), 4, R, kp, w, std::vector<float>(17, 0.0f), {}), Error);
  rt::RootFitOptions ro;
  ro.inlier_m = 0;
  EXPECT_THROW(rt::fit_root(kbody(), 4, R, b, kp, w, ro), Error);
  EXPECT_THROW(rt::fit_root(kbody(), 4, nullptr, b, kp, w, {}), Error);
  rt::PoseRefineOptions po;
  po.joints = 53;
  EXPECT_THROW(rt::refine_pose(kbody(), 4, R, b, kp, w, po), Error);
  po = {};
  po.adaptive_prior = false;
  po.prior = 0;
  EXPECT_THROW(rt::refine_pose(kbody(), 4, R, b, kp, w, po), Error);
  auto empty = rt::refine_pose(kbody(), 0, nullptr, b, nullptr, nullptr, {});
  EXPECT_TRUE(empty.rotations.empty() && empty.keypoints.empty());
}

}  // namespace
}  // namespace skelformer
