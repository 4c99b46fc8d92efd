// Skeletal transformer throughput: network forward (eval, no grad) at batch 1 and 1024 for the cpu and paper
// presets, with and without the mirror test; solve's pose refinement (pose_refine.h) on noisy keypoints of random
// poses. Frames/s is reported as items_per_second.
// Set OMP_NUM_THREADS=1 on a shared machine: OpenBLAS threads that spin under contention slow everything down.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/body/default_body.h"
#include "skelformer/fit/pose_refine.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/runtime/skelformer_options.h"
#include "skelformer/train/ik_benchmark.h"
#include "skelformer/train/pose_statistics.h"

namespace {

void BM_SkelFormerForward(benchmark::State& state, const char* preset, bool mirror) {
  auto o = skelformer::skelformer_preset(preset);
  const int64_t batch = state.range(0);
  for (auto _ : state) {
    auto r = skelformer::measure_inference(o, batch, /*repeats=*/1, mirror);
    state.SetIterationTime(r.ms_per_call / 1000.0);
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["params_M"] = skelformer::measure_inference(o, 1, 1, false).parameters / 1e6;
  state.counters["MMACs_per_frame"] = skelformer::skelformer_macs_per_frame(o) / 1e6;
}

BENCHMARK_CAPTURE(BM_SkelFormerForward, cpu, "cpu", false)->Arg(1)->Arg(1024)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SkelFormerForward, cpu_mirror, "cpu", true)->Arg(1)->Arg(1024)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SkelFormerForward, paper, "paper", false)->Arg(1)->Arg(1024)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(2);

// The refinement of F frames (default options: adaptive prior, 2 steps, the 22 body joints) from their true
// poses, on keypoints with 20 mm noise.
void BM_RefinePose(benchmark::State& state) {
  using namespace skelformer;
  static const BodyModel body = make_default_body();
  static const BodySubset subset(body, "wholebody65", 1);
  const int64_t F = state.range(0);
  torch::manual_seed(1);
  auto R = random_body_poses(F, rest_joints(body, torch::zeros({1, 16})).squeeze(0));
  auto betas = torch::randn({16});
  auto out = forward(body, R, betas.expand({F, 16}), torch::zeros({F, 3}));
  auto kp = regress_keypoints(body, "wholebody65", out.vertices);
  kp = kp + 0.02 * torch::randn_like(kp);
  auto w = torch::ones({F, kp.size(1)});
  PoseRefineOptions o;
  if (state.range(1) == 0) o.adaptive_prior = false;  // one pass with a fixed prior (no noise probe)
  o.iterations = static_cast<int>(state.range(2));
  for (auto _ : state) benchmark::DoNotOptimize(refine_pose(subset, R, betas, kp, w, o));
  state.SetItemsProcessed(state.iterations() * F);
}

// Args: frames, adaptive prior (0/1), iterations.
BENCHMARK(BM_RefinePose)->Args({1, 1, 2})->Args({1, 0, 2})->Args({1, 0, 0})->Args({2048, 1, 2})->Args({2048, 0, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
