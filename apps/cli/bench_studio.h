// `skelformer bench studio`: the capture end to end against a synthetic studio's truth
// (pipeline/studio_benchmark.h). Its options and run function, called from bench.cpp's subcommand table, and
// the clip choice that it shares with `bench accuracy`.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "fit_flags.h"

namespace skelformer::cli {

struct StudioArgs {
  std::vector<std::string> data, clips;
  std::string out, weights, body_name = "default", models, model, shape = "random", resolution = "1920x1080";
  int64_t max_clips = 4, frames = 90;
  int cameras = 4;
  double distance = 3.5;
  uint64_t seed = 1;
  bool keep_images = false;
  FitFlags fit;  // the capture's solve fits (same flags as solve and capture)
};

void add_studio_options(CLI::App* sub, StudioArgs& a);

/// The clips of `bench accuracy` and `bench studio`: up to `max_clips` (0 = all) of the motion files under `data`
/// whose stem matches `patterns` (empty = every file), evenly spaced. Throws Error naming `command` when none
/// matches.
std::vector<std::string> pick_clip_files(const std::vector<std::string>& data, const std::vector<std::string>& patterns,
                                         int64_t max_clips, const std::string& command);
int run_studio(const StudioArgs& a);

}  // namespace skelformer::cli
