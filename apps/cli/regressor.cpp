// `skelformer regressor fit`: the keypoint regressor learned from the 2D detector (paper Sec. 3.3). Bodies posed
// from mocap with random shapes and headings are rendered from four orthogonal studio cameras (synth/studio.h),
// the detector runs on each image, the detections are triangulated, and a softmax regressor over the mesh
// vertices is fitted to the triangulated keypoints (synth/regressor_fit.h). The body is written back with the
// learned regressor as its `wholebody65` layout (what train, solve and synth use when given that body) and the
// regressor it had as `wholebody65_anatomical` (for OpenPose files or exact mocap keypoints).
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "command.h"
#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/synth/regressor_fit.h"
#include "skelformer/synth/studio.h"
#include "skelformer/train/pose_data.h"
#include "skelformer/triangulation/sequence.h"

namespace fs = std::filesystem;

namespace skelformer::cli {
namespace {

constexpr const char* kLayout = "wholebody65";

// The renderer's RGB image as the 8-bit BGR frame the detector reads (as OpenCV decodes a video).
cv::Mat bgr_of(const Image& im) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.rgb.data())), bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

struct Pairs {
  at::Tensor vertices;  // [N, V, 3] float
  at::Tensor targets;   // [N, K, 3] float (NaN where missing)
  at::Tensor weight;    // [N, K] float (triangulation confidence; 0 = missing)
};

// Renders, detects and triangulates `samples` random bodies; stops early at the time limit.
Pairs make_pairs(const BodyModel& body, const PoseData& data, int64_t samples, const DetectorOptions& dopt,
                 const StudioRig& rig_in, uint64_t seed, double time_limit_s) {
  torch::NoGradGuard ng;
  WholeBodyDetector det(dopt);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  torch::manual_seed(seed);
  const int64_t N = data.train.size(0), K = get_layout(kLayout).size();
  const at::Tensor faces = body.faces.to(torch::kCPU, torch::kLong).contiguous();
  std::vector<at::Tensor> vs, ys, ws;
  Progress bar("regressor pairs", samples, "bodies");
  const auto t0 = std::chrono::steady_clock::now();
  int64_t views_found = 0, views = 0;
  for (int64_t i = 0; i < samples; ++i) {
    if (time_limit_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > time_limit_s) {
      log_warn(fmt::format("regressor fit: time limit reached after {} of {} bodies", i, samples));
      break;
    }
    auto R = data.train[static_cast<int64_t>(uni(rng) * N) % N].clone();  // [52, 3, 3]
    // A random heading about the data's up (+y), the root translation removed.
    const double yaw = 2 * M_PI * uni(rng);
    auto Ry = torch::tensor({std::cos(yaw), 0.0, std::sin(yaw), 0.0, 1.0, 0.0, -std::sin(yaw), 0.0, std::cos(yaw)},
                            torch::kFloat).view({3, 3});
    R[0] = torch::matmul(Ry, R[0]);
    auto betas = torch::randn({1, body.num_betas()}).clamp(-2.5, 2.5);
    auto out = forward(body, R.unsqueeze(0).to(body.v_template.device()), betas.to(body.v_template.device()), {});
    auto verts = out.vertices.to(torch::kCPU, torch::kFloat);  // [1, V, 3]
    auto scene = scene_frame(out.joints.to(torch::kCPU, torch::kFloat), verts);
    StudioRig rig = rig_in;
    rig.cameras = 4;
    rig.start_deg = 90.0 * uni(rng);
    const double pelvis_height = out.joints[0][0].dot(torch::tensor({scene.up.x(), scene.up.y(), scene.up.z()},
                                                                     out.joints.options())).item<double>() - scene.floor;
    rig.aim_height = std::max(0.3, pelvis_height);
    rig.height = rig.aim_height + 0.4;
    auto cams = ring_cameras(rig, scene);
    const at::Tensor colors = person_colors(body, rng());
    MultiViewKeypoints2D kp;
    kp.layout = kLayout;
    for (const auto& c : cams) kp.camera_names.push_back(c.name);
    kp.resize(4, 1, 1, K);
    for (int64_t c = 0; c < 4; ++c) {
      auto img = render_studio_frame(verts[0], faces, colors, cams[c], scene, 0.9 * rig.distance).image;
      auto r = det.detect_image(bgr_of(img));
      ++views;
      if (!r.person) continue;
      ++views_found;
      auto k = r.keypoints.to(torch::kFloat).contiguous();
      for (int64_t j = 0; j < K; ++j) {
        float* p = kp.at(c, 0, 0, j);
        const float* q = k.data_ptr<float>() + 3 * j;
        if (q[2] > 0 && std::isfinite(q[0]) && std::isfinite(q[1])) p[0] = q[0], p[1] = q[1], p[2] = q[2];
      }
      kp.person_id(c, 0, 0) = 0;
    }
    TriangulationOptions to;
    auto tri = triangulate_sequence(cams, kp, to);
    if (!tri.persons.empty()) {
      const auto& k3 = tri.persons[0];
      auto y = torch::from_blob(const_cast<float*>(k3.keypoints.data()), {K, 3}, torch::kFloat).clone();
      auto w = torch::from_blob(const_cast<float*>(k3.confidence.data()), {K}, torch::kFloat).clone();
      vs.push_back(verts[0]);
      ys.push_back(y);
      ws.push_back(w);
    }
    bar.advance(1, fmt::format("person found in {} of {} views", views_found, views));
  }
  bar.finish();
  SF_THROW_IF(vs.empty(), "regressor fit: the detector found nobody in any rendered view");
  return {torch::stack(vs), torch::stack(ys), torch::stack(ws)};
}

int run_regressor(const std::vector<std::string>& args) {
  CLI::App app{"The keypoint regressor learned from the 2D detector on rendered bodies (paper Sec. 3.3)",
               "skelformer regressor"};
  app.require_subcommand(1);
  auto* fit = app.add_subcommand("fit", "render posed bodies, detect, triangulate, fit a softmax regressor, write the body");
  std::vector<std::string> data;
  std::string out, body_name = "default", models, model = DetectorOptions{}.pose_model, pairs_in, pairs_out;
  int64_t samples = 10000;
  double holdout = 0.2, time_limit = 0;
  uint64_t seed = 1;
  std::string rows = "validated";
  double validation = 0.2;
  RegressorFitOptions ro;
  StudioRig rig;
  rig.distance = 3.0;
  fit->add_option("--data", data, "mocap for the poses: AMASS npz / BVH files or folders")->expected(1, -1);
  fit->add_option("--out", out, "the body npz to write (the learned regressor as wholebody65)")->required();
  fit->add_option("--body", body_name, "body model: 'default' or an SMPL+H-layout npz")->capture_default_str();
  fit->add_option("--samples", samples, "rendered bodies (four views each)")->check(CLI::PositiveNumber)->capture_default_str();
  fit->add_option("--holdout", holdout, "share of the bodies held out for the residuals")->capture_default_str();
  fit->add_option("--temperature", ro.temperature, "softmax temperature T")->capture_default_str();
  fit->add_option("--outlier", ro.outlier_m, "targets farther than this (m) from the anatomical keypoint are left out "
                  "(0 = none)")->capture_default_str();
  fit->add_option("--iterations", ro.iterations, "L-BFGS iterations")->capture_default_str();
  fit->add_option("--time-limit", time_limit, "stop rendering after this many seconds (0 = none)")->capture_default_str();
  fit->add_option("--distance", rig.distance, "camera distance (m)")->capture_default_str();
  fit->add_option("--models", models, "detector model directory (default: $SKELFORMER_MODELS, else <source>/models)");
  fit->add_option("--model", model, "pose landmark model")->check(CLI::IsMember({"lite", "full", "heavy"}))->capture_default_str();
  fit->add_option("--seed", seed, "random seed")->capture_default_str();
  fit->add_option("--rows", rows, "which keypoints take their learned row: validated (each one whose learned row lies "
                 "closer to the detections of validation bodies the fit did not see), body (every non-hand keypoint) "
                 "or all")->check(CLI::IsMember({"validated", "body", "all"}))->capture_default_str();
  fit->add_option("--validation", validation, "with --rows validated: share of the fitted bodies set aside to choose "
                  "the rows")->capture_default_str();
  fit->add_option("--pairs-out", pairs_out, "also save the (vertices, triangulated keypoints) pairs to this npz");
  fit->add_option("--pairs", pairs_in, "fit on pairs saved by --pairs-out instead of rendering");
  if (int rc = parse_args(app, args); rc >= 0) return rc;

  SF_THROW_IF(!(holdout > 0 && holdout < 1), "regressor fit: --holdout {} (expected in (0, 1))", holdout);
  SF_THROW_IF(!(validation > 0 && validation < 1), "regressor fit: --validation {} (expected in (0, 1))", validation);
  SF_THROW_IF(data.empty() && pairs_in.empty(), "regressor fit: give --data (mocap for the poses) or --pairs");
  ro.validate();
  BodyModel body = load_body_model(body_name);
  SF_THROW_IF(!body.keypoint_regressors.count(kLayout), "regressor fit: the body has no '{}' regressor to start from",
              kLayout);
  Pairs p;
  if (!pairs_in.empty()) {
    const Npz z = read_npz(pairs_in);
    auto get = [&](const char* key, const std::string& shape) {
      return npy_to_tensor(npz_get(z, key, pairs_in, shape), pairs_in + ":" + key, torch::kFloat);
    };
    p = {get("vertices", "[N, V, 3] float"), get("targets", "[N, K, 3] float"), get("weight", "[N, K] float")};
    check_shape(p.vertices, {"N", body.num_vertices(), 3}, "vertices", pairs_in);
    check_shape(p.targets, {p.vertices.size(0), get_layout(kLayout).size(), 3}, "targets", pairs_in);
    check_shape(p.weight, {p.vertices.size(0), get_layout(kLayout).size()}, "weight", pairs_in);
  } else {
    DetectorOptions dopt;
    dopt.models_dir = resolve_models_dir(models, std::string(SKELFORMER_SOURCE_DIR) + "/models");
    dopt.pose_model = model;
    PoseDataOptions pd;  // the default held-out clips stay out of the regressor too
    auto poses = load_pose_data(data, body, pd);
    p = make_pairs(body, poses, samples, dopt, rig, seed, time_limit);
    if (!pairs_out.empty())
      write_npz(pairs_out, {{"vertices", tensor_to_npy(p.vertices)}, {"targets", tensor_to_npy(p.targets)},
                            {"weight", tensor_to_npy(p.weight)}});
  }
  const int64_t N = p.vertices.size(0);
  SF_THROW_IF(p.vertices.size(1) != body.num_vertices(), "regressor fit: the pairs have {} vertices, the body {}",
              p.vertices.size(1), body.num_vertices());
  const int64_t n_hold = std::max<int64_t>(1, static_cast<int64_t>(std::llround(holdout * N)));
  SF_THROW_IF(N - n_hold < 2, "regressor fit: {} bodies are too few (need at least 3)", N);
  // Bodies [0, n_fit) are fitted, [n_fit, n_fit + n_val) choose the rows (--rows validated), the rest are held
  // out for the report.
  const int64_t n_val = rows == "validated" ? std::max<int64_t>(1, std::llround(validation * (N - n_hold))) : 0;
  const int64_t n_fit = N - n_hold - n_val;
  SF_THROW_IF(n_fit < 2, "regressor fit: {} bodies are too few for the fit, the validation and the held-out share", N);
  const auto& anat = body.keypoint_regressors.at(kLayout);
  const auto anat_m = anat.matrix.to(torch::kCPU, torch::kFloat);
  auto res = fit_keypoint_regressor(p.vertices.slice(0, 0, n_fit), p.targets.slice(0, 0, n_fit),
                                    p.weight.slice(0, 0, n_fit), anat_m, ro);
  // Targets of bodies the fit did not see go through the same gate (around the anatomical keypoints), so that
  // both rows are measured on the same targets.
  auto gated = [&](int64_t begin, int64_t end) {
    return gate_targets(anat_m, p.vertices.slice(0, begin, end), p.targets.slice(0, begin, end),
                        p.weight.slice(0, begin, end), ro.outlier_m);
  };
  std::vector<bool> learned(anat.names.size(), true);
  if (rows == "validated") {
    const int64_t b = n_fit, e = n_fit + n_val;
    auto c = choose_rows(res.matrix, anat_m, p.vertices.slice(0, b, e), p.targets.slice(0, b, e), gated(b, e));
    res.matrix = c.matrix;
    learned = c.learned;
  } else if (rows == "body") {
    // The hands keep their anatomical rows: the triangulated hand detections are the noisiest targets.
    for (int k : body_part_keypoints(anat.names, "hands")) learned[k] = false;
    auto m = res.matrix.clone();
    for (size_t k = 0; k < learned.size(); ++k)
      if (!learned[k]) m[k].copy_(anat_m[k]);
    res.matrix = m;
  }
  for (size_t k = 0; k < learned.size(); ++k)
    if (!learned[k]) res.median_after_m[k] = res.median_before_m[k], res.vertices_used[k] = NAN;  // anatomical
  auto hv = p.vertices.slice(0, N - n_hold), ht = p.targets.slice(0, N - n_hold);
  auto hw = gated(N - n_hold, N);
  auto held_before = regressor_residuals(anat_m, hv, ht, hw);
  auto held_after = regressor_residuals(res.matrix, hv, ht, hw);
  auto found = (p.weight > 0).to(torch::kFloat).mean(0);
  std::printf("regressor fit: %lld bodies (%lld fitted, %lld choosing the rows, %lld held out), T = %g\n",
              static_cast<long long>(N), static_cast<long long>(n_fit), static_cast<long long>(n_val),
              static_cast<long long>(n_hold), ro.temperature);
  const auto n_learned = std::count(learned.begin(), learned.end(), true);
  std::printf("rows: %s; %lld of %zu keypoints take the learned row (vertices: nan = the anatomical row)\n",
              rows.c_str(), static_cast<long long>(n_learned), learned.size());
  std::printf("median distance of the regressed keypoints from the triangulated detections (targets farther than "
              "%.0f mm from the anatomical keypoint left out as gross errors)\n", 1000 * ro.outlier_m);
  std::printf("%-18s %8s %9s %9s %12s %12s %12s %12s\n", "keypoint", "found %", "outlier %", "vertices",
              "fit before", "fit after", "held-out bef", "held-out aft");
  for (int64_t k = 0; k < static_cast<int64_t>(anat.names.size()); ++k)
    std::printf("%-18s %8.1f %9.1f %9.1f %9.1f mm %9.1f mm %9.1f mm %9.1f mm\n", anat.names[k].c_str(),
                100.0 * found[k].item<float>(), 100.0 * res.outlier_share[k], res.vertices_used[k],
                1000 * res.median_before_m[k], 1000 * res.median_after_m[k], 1000 * held_before[k],
                1000 * held_after[k]);
  auto mean_finite = [](const std::vector<double>& v) {
    double s = 0;
    int n = 0;
    for (double x : v) if (std::isfinite(x)) s += x, ++n;
    return n ? s / n : NAN;
  };
  std::printf("mean over keypoints of the held-out median: %.1f mm before, %.1f mm after\n",
              1000 * mean_finite(held_before), 1000 * mean_finite(held_after));
  std::printf("non-zero weights: %lld (anatomical %lld); weights below %g pruned\n",
              static_cast<long long>((res.matrix > 0).sum().item<int64_t>()),
              static_cast<long long>((anat.matrix > 0).sum().item<int64_t>()), ro.prune);
  BodyModel outb = body;
  // A body that already has a learned regressor keeps its anatomical one.
  outb.keypoint_regressors.emplace(std::string(kLayout) + "_anatomical", anat);
  outb.keypoint_regressors[kLayout] = KeypointRegressor{res.matrix.to(body.v_template.device()), anat.names};
  write_body_model_npz(outb, out);
  log_info(fmt::format("regressor fit: wrote {} (learned '{}', the previous one as '{}_anatomical')", out, kLayout,
                       kLayout));
  return 0;
}

}  // namespace

SF_REGISTER_COMMAND("regressor", "the keypoint regressor learned from the 2D detector on rendered bodies (fit)",
                    run_regressor);

}  // namespace skelformer::cli
