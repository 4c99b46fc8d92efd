// The LibTorch-free solve (src/skelformer/runtime, docs/runtime.md): the network with the mirror test, and the
// whole solve (network, root / shape / pose fits, poses, joints) on N frames of the shipped weights' rest
// keypoints, turned, moved and noised per frame. Needs the default body's cache file (any LibTorch `solve` or
// `body info` writes it).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "skelformer/io/body_arrays.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/runtime/network.h"
#include "skelformer/runtime/solver.h"
#include "skelformer/runtime/weights_file.h"

namespace {
using namespace skelformer;

const std::string kWeights = std::string(SKELFORMER_SOURCE_DIR) + "/weights/" + kDefaultWeightsFile;

// keypoints [n, K, 3]: the weights' rest keypoints (frame_template [K, 3]) turned about y, moved, 1 cm noise.
std::vector<float> frames(const WeightsFile& w, int64_t n) {
  const NpyArray& t = w.arrays.at("frame_template");
  const std::vector<float> rest = t.to_floats();
  const int64_t K = t.shape[0];
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<float> kp(n * K * 3);
  for (int64_t f = 0; f < n; ++f) {
    const float a = 0.01f * f, c = std::cos(a), s = std::sin(a);
    for (int64_t k = 0; k < K; ++k) {
      const float* p = rest.data() + k * 3;
      float* q = kp.data() + (f * K + k) * 3;
      q[0] = c * p[0] + s * p[2] + 0.001f * f + noise(rng);
      q[1] = p[1] + 0.9f + noise(rng);
      q[2] = -s * p[0] + c * p[2] + noise(rng);
    }
  }
  return kp;
}

void BM_RuntimePredict(benchmark::State& state, bool mirror) {
  const WeightsFile w = read_weights_file(kWeights);
  const runtime::Network net(w.meta.options, w.meta.parents, w.arrays, kWeights);
  const int64_t n = state.range(0), K = w.meta.options.num_keypoints;
  const auto kp = frames(w, n);
  const std::vector<uint8_t> vis(n * K, 1);
  const auto flip = get_layout(w.meta.layout).flip_permutation();
  std::vector<float> R(n * w.meta.options.num_joints * 9), b(n * w.meta.options.num_betas);
  for (auto _ : state) runtime::predict(net, n, kp.data(), vis.data(), flip, mirror, R.data(), b.data());
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK_CAPTURE(BM_RuntimePredict, mirror, true)->Arg(1)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RuntimePredict, no_mirror, false)->Arg(1)->Arg(4096)->Unit(benchmark::kMillisecond);

void BM_RuntimeSolve(benchmark::State& state) {
  const WeightsFile w = read_weights_file(kWeights);
  const BodyArrays body = read_default_body_cache_arrays(default_body_cache_path());
  const runtime::Solver solver(w, body, kWeights);
  const int64_t n = state.range(0), K = w.meta.options.num_keypoints;
  const auto kp = frames(w, n);
  const std::vector<float> conf(n * K, 1.0f);
  for (auto _ : state) {
    auto r = solver.solve(kp, conf, K, w.meta.layout, SolveSettings{});
    benchmark::DoNotOptimize(r.poses.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_RuntimeSolve)->Arg(1)->Arg(4096)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
