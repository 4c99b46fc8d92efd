// Tests of the ik module against the default body: the training FK subset vs body.h, BVH retargeting on real
// CMU data, weights round trip and compatibility errors, `solve` and the evaluation on planted poses, and a short
// training run.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "skelformer/body/body.h"
#include "skelformer/body/default_body.h"
#include "skelformer/body/demo_poses.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/fit/pose_gmm.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/mirroring.h"
#include "skelformer/ik/solver.h"
#include "skelformer/ik/weights.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/train/bvh_retarget.h"
#include "skelformer/train/evaluation.h"
#include "skelformer/train/motion_refit.h"
#include "skelformer/train/pose_data.h"
#include "skelformer/train/pose_statistics.h"
#include "skelformer/train/trainer.h"

namespace skelformer {
namespace {
namespace fs = std::filesystem;

const BodyModel& body() {
  static const BodyModel b = make_default_body();
  return b;
}

at::Tensor rest() {
  return rest_joints(body(), torch::zeros({1, 16})).squeeze(0);
}

std::string tmpdir(const std::string& name) {
  auto p = fs::temp_directory_path() / ("sf_ik_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

TEST(Retarget, CmuBonesPointWhereTheBvhBonesPoint) {
  const std::string path = std::string(SKELFORMER_SHARED_DATA) + "/cmu-bvh/05_02.bvh";
  if (!fs::exists(path)) GTEST_SKIP() << "no ../shared/data/cmu-bvh (real-data test skipped)";
  auto bvh = read_bvh(path);
  ASSERT_TRUE(is_cmu_skeleton(bvh));
  RetargetOptions ro;
  ro.first = 1;
  ro.step = 40;
  auto m = retarget_bvh(bvh, body(), ro, path);
  const int64_t F = m.rotations.size(0);
  ASSERT_GT(F, 10);
  EXPECT_NEAR(m.fps, 3.0, 1e-3);  // Frame Time .0083333 s
  auto out = forward(body(), m.rotations.to(torch::kFloat), torch::zeros({F, 16}), m.trans.to(torch::kFloat),
                     ForwardOptions{true, false});
  auto p = bvh_forward(bvh, 1);
  auto keep = torch::arange(0, p.positions.size(0), 40, torch::kLong);
  auto P = p.positions.index_select(0, keep).to(torch::kFloat) * static_cast<float>(kCmuUnitsToMetres);
  // (SMPL bone a->b, BVH bone c->d): directions agree in every frame.
  const std::vector<std::tuple<int, int, const char*, const char*>> bones = {
      {1, 4, "LeftUpLeg", "LeftLeg"},     {4, 7, "LeftLeg", "LeftFoot"},       {5, 8, "RightLeg", "RightFoot"},
      {16, 18, "LeftArm", "LeftForeArm"}, {18, 20, "LeftForeArm", "LeftHand"}, {19, 21, "RightForeArm", "RightHand"},
      {12, 15, "Neck1", "Head"}};
  for (const auto& [a, b, c, d] : bones) {
    auto s = out.joints.select(1, b) - out.joints.select(1, a);
    auto t = P.select(1, bvh.index(d)) - P.select(1, bvh.index(c));
    auto cosine = (s * t).sum(-1) / (s.norm(2, -1) * t.norm(2, -1));
    EXPECT_GT(cosine.min().item<float>(), 0.995f) << c << "->" << d;
  }
  // Pelvis follows the BVH root.
  EXPECT_TRUE(torch::allclose(out.joints.select(1, 0), P.select(1, 0), 1e-4, 1e-4));
  // Twist comes from the source: the forearm's rotation about its own axis changes the SMPL elbow's local
  // rotation by that twist.
  auto bvh2 = bvh;
  const int fa = bvh2.index("LeftForeArm");
  for (int64_t f = 0; f < bvh2.num_frames; ++f) bvh2.values[f * bvh2.num_channels + bvh2.joints[fa].channel_start + 2] += 30.0;
  auto m2 = retarget_bvh(bvh2, body(), ro, path);
  auto diff = geodesic_distance(m2.rotations.select(1, 18), m.rotations.select(1, 18));
  EXPECT_NEAR(diff.mean().item<double>(), 30.0 * M_PI / 180.0, 1e-3);
}

SkelFormer planted_model(const at::Tensor& pose) {
  SkelFormer model(skelformer_preset("tiny"), body().parents);
  model->set_mean_pose(pose);  // zero heads: the network answers `pose` for every input
  model->eval();
  return model;
}

WeightsMeta meta_for(const SkelFormer& model) {
  WeightsMeta meta;
  meta.options = model->options;
  meta.body_name = body().name;
  meta.body_fingerprint = body_fingerprint(body());
  meta.parents = body().parents;
  meta.info = "test";
  return meta;
}

TEST(Weights, RoundTripAndCompatibilityErrors) {
  torch::manual_seed(1);
  auto pose = axis_angle_to_matrix(torch::randn({52, 3}) * 0.3);
  auto model = planted_model(pose);
  const auto path = tmpdir("weights") + "/w.npz";
  save_skelformer_weights(path, model, meta_for(model));
  auto w = load_skelformer_weights(path);
  EXPECT_EQ(w.meta.options.to_json(), model->options.to_json());
  EXPECT_TRUE(torch::allclose(w.model->mean_pose, pose));
  check_weights_compatible(w.meta, body(), path);
  auto other = body();
  other.keypoint_regressors.erase("wholebody65");
  EXPECT_THROW(check_weights_compatible(w.meta, other, path), Error);
  auto bad_meta = w.meta;
  bad_meta.options.num_betas = 20;
  EXPECT_THROW(check_weights_compatible(bad_meta, body(), path), Error);
  EXPECT_THROW(load_skelformer_weights(path + ".missing"), Error);
  std::ofstream(path + ".junk") << "not a model";
  EXPECT_THROW(load_skelformer_weights(path + ".junk"), Error);
}

// Rewrites one array of a weights file (or removes it when `value` is null) and returns the load error.
std::string load_error_after(const std::string& path, const std::string& key, const NpyArray* value) {
  Npz npz = read_npz(path);
  if (value) npz[key] = *value;
  else npz.erase(key);
  const std::string bad = path + ".tampered.npz";
  write_npz(bad, npz, false);
  try {
    (void)load_skelformer_weights(bad);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Weights, TheNpzFormatRefusesArraysThatAreNotTheNetworksOwn) {
  torch::manual_seed(2);
  auto model = planted_model(axis_angle_to_matrix(torch::randn({52, 3}) * 0.3));
  const auto path = tmpdir("weights_npz") + "/w.npz";
  save_skelformer_weights(path, model, meta_for(model));
  const Npz npz = read_npz(path);
  // A plain npz, readable with numpy: metadata strings, parents and one float32 array per tensor.
  EXPECT_EQ(npz.at("format").to_strings()[0], "skelformer-ik-weights-2");
  EXPECT_EQ(npz.at("parents").to_ints(), body().parents);
  EXPECT_EQ(npz.at("model/mean_pose").shape, (std::vector<int64_t>{52, 3, 3}));
  const std::string some = "model/input_embed.weight";
  ASSERT_TRUE(npz.count(some));
  auto wrong_shape = NpyArray::from_floats(std::vector<float>(7, 0.f), {7});
  EXPECT_NE(load_error_after(path, some, &wrong_shape).find(some), std::string::npos);
  auto with_nan = npz.at(some);
  std::vector<float> values(with_nan.numel(), 0.f);
  values[3] = std::nanf("");
  with_nan = NpyArray::from_floats(values, with_nan.shape);
  EXPECT_NE(load_error_after(path, some, &with_nan).find("NaN"), std::string::npos);
  EXPECT_NE(load_error_after(path, some, nullptr).find(some), std::string::npos);  // missing
  auto extra = NpyArray::from_floats({1.f}, {1});
  EXPECT_NE(load_error_after(path, "model/encoder.9.extra", &extra).find("model/encoder.9.extra"), std::string::npos);
  auto old_format = NpyArray::scalar_string("skelformer-ik-weights-1");
  EXPECT_NE(load_error_after(path, "format", &old_format).find("format"), std::string::npos);
  // Saving the loaded network again gives the same bytes.
  auto w = load_skelformer_weights(path);
  save_skelformer_weights(path + ".again.npz", w.model, w.meta);
  EXPECT_EQ(read_file(path + ".again.npz"), read_file(path));
}

TEST(Weights, ALibTorchArchiveOfFormatOneIsRefusedAndUpgradesToTheSameNetwork) {
  torch::manual_seed(3);
  auto pose = axis_angle_to_matrix(torch::randn({52, 3}) * 0.3);
  auto model = planted_model(pose);
  const auto meta = meta_for(model);
  const auto dir = tmpdir("weights_legacy");
  // Format 1 as earlier versions wrote it: a LibTorch archive of strings, parents and the module.
  torch::serialize::OutputArchive a;
  for (const auto& [k, v] : std::vector<std::pair<std::string, std::string>>{
           {"format", "skelformer-ik-weights-1"}, {"options", meta.options.to_json()}, {"layout", meta.layout},
           {"body_name", meta.body_name}, {"body_fingerprint", meta.body_fingerprint}, {"info", meta.info}})
    a.write(k, c10::IValue(v));
  a.write("parents", torch::tensor(meta.parents, torch::kLong));
  torch::serialize::OutputArchive sub;
  model->save(sub);
  a.write("model", sub);
  a.save_to(dir + "/old.pt");
  EXPECT_TRUE(is_libtorch_archive(dir + "/old.pt"));
  try {
    (void)load_skelformer_weights(dir + "/old.pt");
    ADD_FAILURE() << "a format-1 archive was loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("upgrade-weights"), std::string::npos) << e.what();
  }
  auto old = load_legacy_skelformer_weights(dir + "/old.pt");
  save_skelformer_weights(dir + "/new.npz", old.model, old.meta);
  EXPECT_FALSE(is_libtorch_archive(dir + "/new.npz"));
  auto w = load_skelformer_weights(dir + "/new.npz");
  EXPECT_EQ(w.meta.options.to_json(), meta.options.to_json());
  EXPECT_EQ(w.meta.info, meta.info);
  model->eval();
  auto kp = torch::randn({4, w.meta.options.num_keypoints, 3}) * 0.3;
  auto vis = torch::ones({4, w.meta.options.num_keypoints}, torch::kBool);
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::equal(w.model->forward(kp, vis).rotations, model->forward(kp, vis).rotations));
}

// Keypoints of `pose` with `betas` and `trans` through the body module.
at::Tensor keypoints_of(const at::Tensor& R, const at::Tensor& betas, const at::Tensor& trans) {
  auto out = forward(body(), R, betas, trans);
  return regress_keypoints(body(), "wholebody65", out.vertices);
}

TEST(Solve, RecoversAPlantedPoseAndTranslation) {
  torch::manual_seed(2);
  auto pose = random_body_poses(1, rest()).squeeze(0);
  pose[0] = axis_angle_to_matrix(torch::tensor({0.2f, 1.0f, -0.1f}));
  auto model = planted_model(pose);
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  const int64_t F = 6;
  auto trans = torch::randn({F, 3});
  auto R = pose.expand({F, 52, 3, 3}).contiguous();
  auto kp = keypoints_of(R, torch::zeros({F, 16}), trans);
  auto conf = torch::ones({F, 65});
  conf.slice(1, 30, 40).fill_(0);
  kp.slice(1, 30, 40).fill_(NAN);  // missing keypoints are NaN in the files
  SolveOptions so;
  so.mirror_test = false;
  so.batch = 4;  // two batches
  so.vertices = true;
  auto r = solver.solve(kp, conf, "wholebody65", so);
  EXPECT_TRUE(torch::allclose(r.rotations, R, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(r.trans, trans, 1e-4, 1e-4));
  EXPECT_EQ(r.poses.sizes(), (std::vector<int64_t>{F, 156}));
  EXPECT_EQ(r.betas.sizes(), (std::vector<int64_t>{16}));
  auto gt = forward(body(), R, torch::zeros({F, 16}), trans);
  EXPECT_TRUE(torch::allclose(r.joints, gt.joints, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(r.vertices, gt.vertices, 1e-4, 1e-4));
  EXPECT_EQ(r.keypoint_error.sizes(), (std::vector<int64_t>{F}));
  EXPECT_LT(r.keypoint_error.max().item<double>(), 1e-4);  // the answer's keypoints sit on the exact input
  auto so0 = so;
  so0.pose_iterations = 0;  // keypoint_error without the refinement's keypoints
  auto r0 = solver.solve(kp, conf, "wholebody65", so0);
  EXPECT_LT(r0.keypoint_error.max().item<double>(), 1e-4);
  // Another layout maps by name (coco17 has the body keypoints only).
  auto map = layout_mapping(get_layout("wholebody65"), get_layout("coco17"));
  std::vector<int64_t> idx(map.begin(), map.end());
  auto kp17 = kp.index_select(1, torch::tensor(idx, torch::kLong));
  auto r17 = solver.solve(kp17, torch::ones({F, 17}), "coco17", so);
  EXPECT_TRUE(torch::allclose(r17.trans, trans, 1e-3, 1e-3));
  EXPECT_THROW(solver.solve(kp17, torch::ones({F, 17}), "wholebody65", so), Error);
}

TEST(Solve, FitsTheSequenceShapeAndRootToTheKeypoints) {
  torch::manual_seed(5);
  auto pose = random_body_poses(1, rest()).squeeze(0);
  auto model = planted_model(pose);  // answers `pose` and the zero shape for any input
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  const int64_t F = 5;
  auto betas = torch::randn({16});
  auto trans = torch::randn({F, 3});
  auto R = pose.expand({F, 52, 3, 3}).contiguous();
  auto turned = R.clone();  // the keypoints' body is turned 8 degrees at the root
  turned.select(1, 0).copy_(torch::matmul(axis_angle_to_matrix(torch::tensor({0.0f, 0.14f, 0.0f})), R.select(1, 0)));
  auto kp = keypoints_of(turned, betas.expand({F, 16}), trans);
  SolveOptions so;
  so.mirror_test = false;
  so.vertices = true;
  so.pose_iterations = 0;  // the root and shape fits alone (the pose refinement has its own test below)
  auto r = solver.solve(kp, torch::ones({F, 65}), "wholebody65", so);
  so.fit_shape = so.refine_root = false;
  auto plain = solver.solve(kp, torch::ones({F, 65}), "wholebody65", so);
  // Without the fits: the network's shape (zero) and root.
  EXPECT_EQ(plain.betas.abs().max().item<double>(), 0.0);
  EXPECT_TRUE(torch::allclose(plain.rotations, R, 1e-5, 1e-5));
  // With them: the root turned onto the keypoints, and the part of the shape that keypoints show. Some shape
  // components barely move the keypoints; the prior keeps those near the network's answer.
  auto gt = forward(body(), turned, betas.expand({F, 16}), trans).vertices;
  const double mpvpe = (r.vertices - gt).norm(2, -1).mean().item<double>();
  const double mpvpe_plain = (plain.vertices - gt).norm(2, -1).mean().item<double>();
  EXPECT_LT(mpvpe, 0.5 * mpvpe_plain) << mpvpe << " vs " << mpvpe_plain;
  EXPECT_LT(geodesic_distance(r.rotations.select(1, 0), turned.select(1, 0)).max().item<double>(), 0.01);  // 0.6 deg
  EXPECT_LT((r.trans - trans).norm(2, -1).max().item<double>(), 0.01);
  EXPECT_TRUE(torch::allclose(r.poses.slice(1, 0, 3), matrix_to_axis_angle(r.rotations.select(1, 0)), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(r.rotations.slice(1, 1), R.slice(1, 1)));  // only the root moves
}

TEST(Solve, RefinesThePoseOntoTheKeypoints) {
  torch::manual_seed(6);
  auto pose = random_body_poses(1, rest()).squeeze(0);
  auto model = planted_model(pose);  // answers `pose` for any input
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  const int64_t F = 4;
  // The keypoints' body: the planted pose with its arms and legs bent ~10 degrees further at every joint.
  auto truth = pose.expand({F, 52, 3, 3}).contiguous();
  for (int64_t j : {1, 2, 4, 5, 16, 17, 18, 19})
    truth.select(1, j).copy_(torch::matmul(axis_angle_to_matrix(torch::randn({F, 3}) * 0.1), truth.select(1, j)));
  auto trans = torch::randn({F, 3});
  auto kp = keypoints_of(truth, torch::zeros({F, 16}), trans);
  auto noisy = kp + 0.005 * torch::randn_like(kp);
  SolveOptions so;
  so.mirror_test = false;
  auto refined = solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so);
  so.pose_iterations = 0;
  auto plain = solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so);
  auto gt = forward(body(), truth, torch::zeros({F, 16}), trans).joints;
  const double e_refined = (refined.joints - gt).norm(2, -1).mean().item<double>();
  const double e_plain = (plain.joints - gt).norm(2, -1).mean().item<double>();
  EXPECT_LT(e_refined, 0.4 * e_plain) << e_refined << " vs " << e_plain;
  // solve reports how far its keypoints are from the input: ~ the noise (5 mm per axis) after the refinement.
  EXPECT_LT(refined.keypoint_error.mean().item<double>(), 0.5 * plain.keypoint_error.mean().item<double>());
  EXPECT_LT(refined.keypoint_error.max().item<double>(), 0.012);
  EXPECT_GT(refined.noise_m, 0.002);  // the adaptive prior's estimate of the 5 mm noise
  EXPECT_LT(refined.noise_m, 0.006);
  EXPECT_TRUE(torch::equal(refined.rotations.slice(1, 22), plain.rotations.slice(1, 22)));  // fingers as answered
}

TEST(Refit, TakesTheNetworksConventionAndKeepsTheKeypointsAndFingers) {
  torch::manual_seed(9);
  auto pose = random_body_poses(1, rest()).squeeze(0);
  auto model = planted_model(pose);  // the "convention": answers `pose` for any input
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  const int64_t F = 5;
  PoseClip clip;
  clip.name = "clip";
  clip.fps = 30;
  clip.trans = torch::randn({F, 3});
  // A clip the network's answer explains: the refit keeps it (the keypoints decide nothing else).
  clip.rotations = pose.expand({F, 52, 3, 3}).contiguous();
  RefitOptions ro;
  ro.mirror_test = false;  // the planted answer is not mirror-symmetric
  auto same = refit_clip(solver, clip, ro);
  EXPECT_LT(same.joint_change.slice(1, 0, 22).max().item<double>(), 1e-3);
  EXPECT_LT(same.keypoint_error.max().item<double>(), 1e-4);
  // A clip bent ~10 degrees away at the limbs, with other fingers: the refit moves onto its keypoints, and the
  // fingers stay the clip's.
  for (int64_t j : {1, 2, 4, 5, 16, 17, 18, 19})
    clip.rotations.select(1, j).copy_(
        torch::matmul(axis_angle_to_matrix(torch::randn({F, 3}) * 0.1), clip.rotations.select(1, j)));
  clip.rotations.slice(1, 22, 52).copy_(random_body_poses(F, rest()).slice(1, 22, 52));
  auto r = refit_clip(solver, clip, ro);
  ASSERT_EQ(r.rotations.sizes(), clip.rotations.sizes());
  EXPECT_TRUE(torch::equal(r.rotations.slice(1, 22, 52), clip.rotations.slice(1, 22, 52)));
  EXPECT_TRUE(torch::allclose(r.joint_change, geodesic_distance(r.rotations, clip.rotations), 1e-5, 1e-5));
  auto kp = keypoints_of(clip.rotations, torch::zeros({F, 16}), clip.trans);
  auto kr = keypoints_of(r.rotations, r.betas.expand({F, 16}), r.trans);
  EXPECT_TRUE(torch::allclose(r.keypoint_error, (kr - kp).norm(2, -1).mean(1), 1e-5, 1e-6));
  auto so = SolveOptions{};
  so.mirror_test = false;
  so.pose_iterations = 0;
  auto plain = solver.solve(kp, torch::ones({F, 65}), "wholebody65", so);
  EXPECT_LT(r.keypoint_error.mean().item<double>(), 0.3 * plain.keypoint_error.mean().item<double>());
  EXPECT_LT(r.keypoint_error.max().item<double>(), 0.005);
  clip.trans = torch::randn({F - 1, 3});
  EXPECT_THROW(refit_clip(solver, clip, ro), Error);
}

TEST(Solve, MirrorTestKeepsASymmetricPlantedPose) {
  torch::manual_seed(3);
  auto pose = random_body_poses(1, rest()).squeeze(0);
  pose = svd_orthogonalize(pose + mirror_rotations(pose.unsqueeze(0), smplh_flip_permutation()).squeeze(0));
  auto model = planted_model(pose);
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  auto trans = torch::tensor({{0.1f, 0.9f, -0.3f}});
  auto kp = keypoints_of(pose.unsqueeze(0), torch::zeros({1, 16}), trans);
  auto r = solver.solve(kp, torch::ones({1, 65}), "wholebody65", SolveOptions{});
  EXPECT_TRUE(torch::allclose(r.rotations.squeeze(0), pose, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(r.trans, trans, 1e-4, 1e-4));
}

TEST(Evaluate, ScoresEachJointAgainstTheTruthAndTheMeanPose) {
  torch::manual_seed(5);
  auto P = random_body_poses(1, rest()).squeeze(0);  // the planted network answers its mean pose P everywhere
  auto model = planted_model(P);
  IkSolver solver({model, meta_for(model)}, body(), "planted");
  const int64_t F = 4;
  PoseClip c;
  c.name = "clip";
  c.rotations = random_body_poses(F, rest());
  c.rotations.slice(1, 22, 52).copy_(torch::eye(3).expand({F, 30, 3, 3}));  // like a retargeted BVH clip
  c.trans = torch::zeros({F, 3});
  c.has_hands = false;
  EvalOptions eo;
  eo.occlusion = 0;
  eo.noise_m = 0;
  eo.solve.mirror_test = false;
  eo.solve.refine_root = eo.solve.fit_shape = false;
  eo.solve.pose_iterations = 0;
  eo.recorded_hands = true;
  auto m = evaluate_solver(solver, {c}, eo);
  auto expect = (geodesic_distance(P.expand_as(c.rotations), c.rotations).mean(0) * (180.0 / M_PI)).to(torch::kDouble);
  ASSERT_EQ(m.frames, F);
  ASSERT_EQ(m.joint_rotation_error_deg.size(), 52u);
  ASSERT_EQ(m.mean_pose_joint_rotation_error_deg.size(), 52u);
  for (int64_t j = 0; j < 52; ++j) {
    EXPECT_NEAR(m.joint_rotation_error_deg[j], expect[j].item<double>(), 1e-2) << "joint " << j;
    EXPECT_NEAR(m.mean_pose_joint_rotation_error_deg[j], expect[j].item<double>(), 1e-2) << "joint " << j;
  }
  EXPECT_NEAR(m.rotation_error_deg, expect.mean().item<double>(), 1e-2);
  EXPECT_NEAR(m.body_rotation_error_deg, expect.slice(0, 0, 22).mean().item<double>(), 1e-2);
  // Without recorded_hands the rest hands are replaced by random natural ones: the body joints score the same,
  // the finger joints differently.
  eo.recorded_hands = false;
  auto r = evaluate_solver(solver, {c}, eo);
  double body_diff = 0, hand_diff = 0;
  for (int64_t j = 0; j < 52; ++j)
    (j < 22 ? body_diff : hand_diff) += std::abs(r.joint_rotation_error_deg[j] - m.joint_rotation_error_deg[j]);
  EXPECT_LT(body_diff, 1e-2);
  EXPECT_GT(hand_diff, 30.0);  // more than a degree per finger joint on average
}

PoseData synthetic_data() {
  torch::manual_seed(4);
  PoseData d;
  d.train = random_body_poses(256, rest());
  d.train_has_hands = torch::ones({256}, torch::kBool);
  PoseClip c;
  c.name = "val";
  c.rotations = random_body_poses(32, rest());
  c.trans = torch::zeros({32, 3});
  c.has_hands = true;
  d.validation.push_back(c);
  return d;
}

TEST(Train, LossFallsAndResumeContinues) {
  auto data = synthetic_data();
  TrainOptions t;
  t.iterations = 80;
  t.batch = 32;
  t.warmup = 5;
  t.lr = 1e-2;
  // A small problem that a tiny model learns in 40 steps: upright, unrotated bodies, light corruption.
  t.augment.yaw_max_deg = 0;
  t.augment.tilt_max_deg = 0;
  t.augment.occlusion_max = 0.1;
  t.augment.noise_max_m = 0.005;
  t.augment.outlier_prob = 0;
  t.loss_vertices = 128;
  t.validate_every = 40;
  t.checkpoint_every = 40;
  t.validation_frames = 32;
  t.out_dir = tmpdir("train");
  t.seed = 5;
  t.device = "cpu";
  auto s = train_skelformer(skelformer_preset("tiny"), t, body(), data);
  EXPECT_EQ(s.iterations, 80);
  EXPECT_LT(s.last_loss, 0.97 * s.first_loss) << s.first_loss << " -> " << s.last_loss;
  EXPECT_TRUE(fs::exists(t.out_dir + "/best.npz"));
  EXPECT_TRUE(fs::exists(t.out_dir + "/last.optim.pt"));
  EXPECT_GE(s.best_iteration, 40);
  // Resume to 90: starts at 80.
  t.iterations = 90;
  t.resume = true;
  auto s2 = train_skelformer(skelformer_preset("tiny"), t, body(), data);
  EXPECT_EQ(s2.iterations, 90);
  auto w = load_skelformer_weights(t.out_dir + "/last.npz");
  EXPECT_NE(w.meta.info.find("iterations=90"), std::string::npos) << w.meta.info;

  // --init: a new run (own folder, schedule from iteration 0) that starts from the trained weights, so its first
  // losses are those of a trained model, not of the untrained one.
  TrainOptions f = t;
  f.resume = false;
  f.init_weights = t.out_dir + "/last.npz";
  f.out_dir = tmpdir("train_init");
  f.iterations = 10;
  f.warmup = 10;
  auto s3 = train_skelformer(skelformer_preset("tiny"), f, body(), data);
  EXPECT_EQ(s3.iterations, 10);
  EXPECT_LT(s3.first_loss, 0.97 * s.first_loss) << s.first_loss << " vs " << s3.first_loss;
  // Weights of another preset, or --init together with --resume, are errors.
  EXPECT_THROW(train_skelformer(skelformer_preset("cpu"), f, body(), data), Error);
  f.resume = true;
  EXPECT_THROW(train_skelformer(skelformer_preset("tiny"), f, body(), data), Error);
}

// The shipped weights are found without being named, fit the default body, and solve clean keypoints of the
// demo poses (rest, walk, reach) seen from any heading: the local rotations do not depend on the heading (the
// canonical frame), and the joints land near the truth (16.0 mm MPJPE for the weights shipped on 2026-12-16).
TEST(ShippedWeights, SolveTheDemoPosesFromAnyHeading) {
  const std::string path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);
  IkSolver solver(load_skelformer_weights(path), body(), path);
  auto base = axis_angle_to_matrix(demo_poses().view({-1, 52, 3}));  // [3, 52, 3, 3]
  const int64_t P = base.size(0);
  std::vector<at::Tensor> Rs;
  for (double yaw : {0.0, 1.7, -2.6}) {
    auto R = base.clone();
    auto turn = axis_angle_to_matrix(torch::tensor({0.1f, static_cast<float>(yaw), -0.05f}));
    R.select(1, 0).copy_(torch::matmul(turn, R.select(1, 0)));
    Rs.push_back(R);
  }
  auto R = torch::cat(Rs);  // [3P, 52, 3, 3]
  const int64_t F = R.size(0);
  torch::manual_seed(4);
  auto trans = torch::randn({F, 3});
  auto kp = keypoints_of(R, torch::zeros({F, 16}), trans);
  auto r = solver.solve(kp, torch::ones({F, 65}), "wholebody65");
  SolveOptions network_only;
  network_only.pose_iterations = 0;
  auto r0 = solver.solve(kp, torch::ones({F, 65}), "wholebody65", network_only);
  auto gt = forward(body(), R, torch::zeros({F, 16}), trans);
  const double mpjpe_mm = 1000 * (r.joints - gt.joints).norm(2, -1).mean().item<double>();
  const double mpjpe0_mm = 1000 * (r0.joints - gt.joints).norm(2, -1).mean().item<double>();
  RecordProperty("mpjpe_mm", std::to_string(mpjpe_mm));
  EXPECT_LT(mpjpe0_mm, 30.0) << "MPJPE without the pose refinement " << mpjpe0_mm << " mm";
  EXPECT_LT(mpjpe_mm, 0.7 * mpjpe0_mm) << "MPJPE " << mpjpe_mm << " mm";
  // The network's local rotations do not depend on the heading (canonical frame); the refinement is
  // equivariant too, up to float32 rounding in its iterations.
  for (int64_t v = 1; v < 3; ++v) {
    auto same = [&](const SolveResult& x, double tol) {
      auto a = x.rotations.slice(0, 0, P).slice(1, 1), b = x.rotations.slice(0, v * P, (v + 1) * P).slice(1, 1);
      EXPECT_LT(geodesic_distance(a, b).max().item<double>(), tol) << "heading " << v;
    };
    same(r0, 2e-3);
    same(r, 1e-2);
  }
}

TEST(ShippedWeights, TheOptimisationSolversFitTheDemoPoses) {
  const std::string path = resolve_weights_path("", SKELFORMER_SOURCE_DIR);
  IkSolver solver(load_skelformer_weights(path), body(), path);
  const PoseGmm prior = read_pose_gmm(resolve_pose_prior_path("", SKELFORMER_SOURCE_DIR));
  auto R = axis_angle_to_matrix(demo_poses().view({-1, 52, 3})).repeat({3, 1, 1, 1});  // [9, 52, 3, 3]
  const int64_t F = R.size(0);
  torch::manual_seed(5);
  R.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({F, 3}) * 0.4));
  auto trans = torch::randn({F, 3});
  auto kp = keypoints_of(R, torch::zeros({F, 16}), trans);
  auto noisy = kp + 0.01 * torch::randn_like(kp);
  auto gt = forward(body(), R, torch::zeros({F, 16}), trans).joints;
  auto mpjpe = [&](const SolveResult& r) { return (r.joints - gt).norm(2, -1).mean().item<double>(); };
  auto stages = [](const SolveResult& r) {
    std::string s;
    for (const auto& [name, sec] : r.stage_seconds) s += name + ";";
    return s;
  };
  SolveOptions so;
  const auto plain = solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so);
  so.pose_prior_gmm = &prior;
  so.optim.iterations = 40;
  for (const std::string name : {"optim", "optim-temporal", "transformer+refine"}) {
    so.solver = name;
    auto r = solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so);
    ASSERT_EQ(r.joints.sizes(), plain.joints.sizes()) << name;
    EXPECT_TRUE(torch::isfinite(r.poses).all().item<bool>()) << name;
    // The answer's keypoints sit near the input (10 mm noise per axis: ~17 mm per keypoint), from the mean pose too.
    EXPECT_LT(torch::nanmedian(r.keypoint_error).item<double>(), name == "transformer+refine" ? 0.025 : 0.04) << name;
    if (name == "transformer+refine") {
      EXPECT_LE(mpjpe(r), 1.05 * mpjpe(plain)) << mpjpe(r) << " vs the transformer's " << mpjpe(plain);
      EXPECT_NE(stages(r).find("optim refinement"), std::string::npos) << stages(r);
      EXPECT_TRUE(torch::allclose(r.betas, plain.betas));  // the refinement keeps the transformer's shape
    } else {
      EXPECT_EQ(stages(r).find("network"), std::string::npos) << stages(r);  // no network from the mean pose
      EXPECT_LT(mpjpe(r), 0.06) << name;
    }
  }
  // A solver without its prior, or an unknown one, is an error before anything runs.
  so.pose_prior_gmm = nullptr;
  so.solver = "optim";
  EXPECT_THROW(solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so), Error);
  so.solver = "vposer";
  EXPECT_THROW(solver.solve(noisy, torch::ones({F, 65}), "wholebody65", so), Error);
}

TEST(Train, LearningRateSchedule) {
  TrainOptions t;
  t.iterations = 10000;
  EXPECT_NEAR(learning_rate(t, 0), 1e-7, 1e-12);
  EXPECT_NEAR(learning_rate(t, 2000), 1e-3, 1e-12);
  EXPECT_NEAR(learning_rate(t, 1000), 1e-3 * (1e-4 + (1 - 1e-4) * 0.5), 1e-12);
  EXPECT_NEAR(learning_rate(t, 10000), 1e-7, 1e-12);
  EXPECT_LT(learning_rate(t, 6000), 1e-3);
}

}  // namespace
}  // namespace skelformer
