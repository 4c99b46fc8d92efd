// skelformer bench ik: throughput of the skeletal transformer presets (inference frames/s, training samples/s).
#include <torch/torch.h>

#include "command.h"
#include "skelformer/core/check.h"
#include "skelformer/ik/skelformer_options.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/train/ik_benchmark.h"

namespace skelformer::cli {
namespace {

int run_bench(const std::vector<std::string>& args) {
  CLI::App app{"Benchmarks"};
  app.require_subcommand(1);
  auto* ik = app.add_subcommand("ik", "skeletal transformer: frames/s at batch 1 and 1024, training samples/s");
  std::vector<std::string> configs = {"cpu", "paper"};
  std::vector<int64_t> batches = {1, 1024};
  int repeats = 0, train_iterations = 5;
  int64_t train_batch = 256;
  bool mirror = false, no_train = false;
  std::string profile;
  std::string body_name = "default", layout = "wholebody65";
  ik->add_option("--config", configs, "presets or JSON config files (default: cpu paper)");
  ik->add_option("--batch", batches, "inference batch sizes (default: 1 1024)");
  ik->add_option("--repeats", repeats, "timed calls per batch size (0 = about 2 s worth)")->capture_default_str();
  ik->add_flag("--mirror", mirror, "include the mirror test (two passes + averaging), as `solve` does by default");
  ik->add_option("--train-batch", train_batch, "training batch size")->capture_default_str();
  ik->add_option("--train-iterations", train_iterations, "timed training iterations")->capture_default_str();
  ik->add_flag("--no-train", no_train, "skip the training measurement");
  ik->add_option("--profile", profile, "write a Chrome trace of the timed inference calls (about://tracing)");
  ik->add_option("--body", body_name, "body model for training")->capture_default_str();
  if (int rc = parse_args(app, args); rc >= 0) return rc;
  std::printf("threads: %d\n", at::get_num_threads());
  for (const auto& c : configs) {
    auto o = load_skelformer_options(c);
    for (auto b : batches) {
      int n = repeats;
      if (n <= 0) {  // calibrate to ~2 s
        auto probe = measure_inference(o, b, 1, mirror);
        n = std::max(1, static_cast<int>(2000.0 / std::max(probe.ms_per_call, 1e-3)));
      }
      auto r = measure_inference(o, b, n, mirror, profile.empty() ? "" : profile + "." + std::to_string(b) + ".json");
      std::printf("%-6s params %.3f M  MACs/frame %.1f M  batch %5lld%s: %10.0f frames/s  (%.2f ms per call, %d calls)\n",
                  c.c_str(), r.parameters / 1e6, r.macs_per_frame / 1e6, static_cast<long long>(b),
                  mirror ? " +mirror" : "", r.frames_per_second, r.ms_per_call, n);
      std::fflush(stdout);
    }
    if (!no_train) {
      auto body = load_body_model(body_name);
      double sps = measure_training(o, body, layout, train_batch, train_iterations);
      std::printf("%-6s training (batch %lld, FK + augmentation + backward + AdamW): %.0f samples/s\n", c.c_str(),
                  static_cast<long long>(train_batch), sps);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
SF_REGISTER_COMMAND("bench", "benchmarks (bench ik: skeletal transformer throughput)", run_bench);
}  // namespace skelformer::cli
