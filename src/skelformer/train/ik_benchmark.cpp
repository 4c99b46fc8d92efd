#include "skelformer/train/ik_benchmark.h"

#include <torch/torch.h>

#include <torch/csrc/autograd/profiler.h>

#include <chrono>
#include <memory>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/geometry/rotation.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/ik/solver.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/train/pose_data.h"
#include "skelformer/train/pose_statistics.h"
#include "skelformer/train/trainer.h"

namespace skelformer {
namespace {

std::vector<int64_t> smplh_parents() { return family_parents(BodyFamily::kSMPLH); }

}  // namespace

IkThroughput measure_inference(const SkelFormerOptions& o, int64_t batch, int repeats, bool mirror_test,
                               const std::string& profile_path) {
  torch::NoGradGuard ng;
  torch::manual_seed(0);
  SkelFormer model(o, smplh_parents());
  model->eval();
  auto kp = torch::randn({batch, o.num_keypoints, 3}) * 0.3;
  auto vis = torch::rand({batch, o.num_keypoints}) > 0.2;
  std::vector<int64_t> kflip(o.num_keypoints);
  for (int i = 0; i < o.num_keypoints; ++i) kflip[i] = i;
  if (o.num_keypoints == 65) {
    auto f = get_layout("wholebody65").flip_permutation();
    kflip.assign(f.begin(), f.end());
  }
  auto call = [&] { (void)predict_with_mirror_test(model, kp, vis, kflip, mirror_test); };
  call();
  std::unique_ptr<torch::autograd::profiler::RecordProfile> profile;
  if (!profile_path.empty()) profile = std::make_unique<torch::autograd::profiler::RecordProfile>(profile_path);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) call();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  IkThroughput r;
  r.parameters = model->num_parameters();
  r.macs_per_frame = skelformer_macs_per_frame(o);
  r.ms_per_call = 1000.0 * s / repeats;
  r.frames_per_second = batch * repeats / s;
  return r;
}

double measure_training(const SkelFormerOptions& o, const BodyModel& body, const std::string& layout, int64_t batch,
                        int iterations) {
  // Synthetic poses only (no files needed); the cost of a data batch is the same.
  PoseData data;
  data.train = random_body_poses(4096, torch::zeros({52, 3}));
  data.train_has_hands = torch::zeros({4096}, torch::kBool);
  TrainOptions t;
  t.layout = layout;
  t.batch = batch;
  t.iterations = iterations + 1;
  t.warmup = 0;
  t.out_dir = (std::filesystem::temp_directory_path() / "skelformer_bench_train").string();
  t.validate_every = 1 << 30;
  t.checkpoint_every = 1 << 30;
  auto s = train_skelformer(o, t, body, data);
  return s.samples_per_second;
}

SolverThroughput measure_solver(const IkSolver& solver, const SolveOptions& options, int64_t frames, int calls) {
  torch::NoGradGuard ng;
  torch::manual_seed(0);
  const auto& body = solver.body();
  const std::string layout = solver.meta().layout;
  auto rest = rest_joints(body, torch::zeros({1, body.num_betas()}, body.v_template.options())).squeeze(0).cpu();
  auto R = random_body_poses(frames, rest.to(torch::kFloat));
  R.select(1, 0).copy_(axis_angle_to_matrix(torch::randn({frames, 3}) * 0.5));
  auto out = forward(body, R.to(body.device()), torch::zeros({frames, body.num_betas()}, body.v_template.options()),
                     torch::zeros({frames, 3}, body.v_template.options()));
  auto kp = regress_keypoints(body, layout, out.vertices).cpu();
  kp = kp + 0.01 * torch::randn_like(kp);
  auto conf = (torch::rand({frames, kp.size(1)}) >= 0.2).to(torch::kFloat);
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  solver.solve(kp, conf, layout, options);  // warm-up
  const double first = std::chrono::duration<double>(Clock::now() - t0).count();
  SolverThroughput r;
  r.calls = calls > 0 ? calls : std::max(1, static_cast<int>(2.0 / std::max(first, 1e-6)));
  t0 = Clock::now();
  for (int i = 0; i < r.calls; ++i) solver.solve(kp, conf, layout, options);
  const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
  r.ms_per_call = 1000 * sec / r.calls;
  r.frames_per_second = frames * r.calls / sec;
  return r;
}

}  // namespace skelformer
