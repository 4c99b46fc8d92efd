// skelformer: one binary, one subcommand per stage (see `skelformer --help`).
#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <thread>

#include "command.h"
#include "skelformer/core/allocator.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"

namespace skelformer::cli {

std::vector<Command>& command_table() {
  static std::vector<Command> table;
  return table;
}

}  // namespace skelformer::cli

namespace {

void usage(FILE* out) {
  auto table = skelformer::cli::command_table();
  std::sort(table.begin(), table.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::fprintf(out, "SkelFormer-C++: markerless multi-view motion capture to SMPL+H\n\nusage: skelformer <command> [options]\n\ncommands:\n");
  for (const auto& c : table) std::fprintf(out, "  %-12s %s\n", c.name.c_str(), c.help.c_str());
  std::fprintf(out, "\n`skelformer <command> --help` describes a command's options.\n");
}

// Debian's LibTorch starts with one intra-op thread; use every core unless the user chose
// (OMP_NUM_THREADS or SKELFORMER_THREADS).
void init_threads() {
  const char* sf = std::getenv("SKELFORMER_THREADS");
  if (sf && std::atoi(sf) > 0) {
    at::set_num_threads(std::atoi(sf));
  } else if (!std::getenv("OMP_NUM_THREADS")) {
    at::set_num_threads(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  }
}

}  // namespace

int main(int argc, char** argv) {
  skelformer::keep_freed_memory();  // before any thread starts: tensor temporaries reuse the heap
  init_threads();
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("skelformer 0.1.0\n");
    return 0;
  }
  for (const auto& c : skelformer::cli::command_table()) {
    if (c.name != name) continue;
    std::vector<std::string> args(argv + 2, argv + argc);
    return skelformer::cli::run_guarded([&] { return c.run(args); });
  }
  std::fprintf(stderr, "skelformer: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
