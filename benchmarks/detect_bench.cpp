// ms per frame per view of the 2D whole-body detector (tracked landmarks, as in a video: the person detector
// runs only on the first frame), for lite / full / heavy, with and without hands, on a real 1088 x 1920 frame
// of the Pose2Sim demo; plus the person detector alone. Needs the models (scripts/fetch_models.sh) and
// ../shared/data; skipped otherwise.
//   detect_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "skelformer/detect/wholebody_detector.h"
#include "skelformer/io/video_io.h"

namespace {

std::string models_dir() {
  const char* env = std::getenv("SKELFORMER_MODELS");
  return env && *env ? env : std::string(SKELFORMER_SOURCE_DIR) + "/models";
}

const cv::Mat* demo_frame() {
  static cv::Mat frame;
  static bool tried = false;
  if (!tried) {
    tried = true;
    std::string v = std::string(SKELFORMER_SHARED_DATA) +
                    "/pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/videos/cam01.mp4";
    if (std::filesystem::exists(v)) skelformer::VideoReader(v).read(frame);
  }
  return frame.empty() ? nullptr : &frame;
}

bool ready(benchmark::State& state) {
  if (!std::filesystem::exists(models_dir() + "/blazepose-detector.json")) {
    state.SkipWithError("models absent: run scripts/fetch_models.sh");
    return false;
  }
  if (!demo_frame()) {
    state.SkipWithError("../shared/data/pose2sim-demo absent");
    return false;
  }
  return true;
}

void BM_DetectTracked(benchmark::State& state, const char* model, bool hands) {
  if (!ready(state)) return;
  skelformer::DetectorOptions opt;
  opt.models_dir = models_dir();
  opt.pose_model = model;
  opt.hands = hands;
  skelformer::WholeBodyDetector det(opt);
  skelformer::PoseTrack track;
  det.process(*demo_frame(), track);  // first frame: detector + landmarks
  for (auto _ : state) {
    auto r = det.process(*demo_frame(), track);
    benchmark::DoNotOptimize(r.keypoints);
  }
  // The time column is the time per view; this is its inverse (an inverted rate would print with a bogus "s").
  state.counters["views_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
}

void BM_PersonDetector(benchmark::State& state) {
  if (!ready(state)) return;
  skelformer::PoseDetector det(models_dir());
  cv::Mat rgb;
  cv::cvtColor(*demo_frame(), rgb, cv::COLOR_BGR2RGB);
  for (auto _ : state) benchmark::DoNotOptimize(det.detect(rgb));
}

BENCHMARK_CAPTURE(BM_DetectTracked, lite_hands, "lite", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTracked, lite_nohands, "lite", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTracked, full_hands, "full", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTracked, full_nohands, "full", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTracked, heavy_hands, "heavy", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTracked, heavy_nohands, "heavy", false)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PersonDetector)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
