// `skelformer bench studio`: the capture end to end against a synthetic studio's truth
// (pipeline/studio_benchmark.h). Its options and run function, called from bench.cpp's subcommand table.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace skelformer::cli {

struct StudioArgs {
  std::vector<std::string> data, clips;
  std::string out, weights, body_name = "default", models, model = "full", shape = "random", resolution = "1920x1080";
  int64_t max_clips = 4, frames = 90;
  int cameras = 4;
  double distance = 3.5;
  uint64_t seed = 1;
  bool keep_images = false;
};

void add_studio_options(CLI::App* sub, StudioArgs& a);
int run_studio(const StudioArgs& a);

}  // namespace skelformer::cli
