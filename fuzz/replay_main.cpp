// Replays files through the fuzz targets without libFuzzer (the ctest fuzz_replay_<target>, built with
// AddressSanitizer and UndefinedBehaviorSanitizer where the compiler has them).
// Usage: sf_fuzz_replay TARGET FILE_OR_FOLDER...   (folders: every regular file in them, in name order)
//        sf_fuzz_replay --list
// Prints one line per input, exits 0 when every input passed; a finding aborts (fuzz_target.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_target.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  auto& targets = skelformer::fuzz::registry();
  if (argc == 2 && std::string(argv[1]) == "--list") {
    for (const auto& [name, fn] : targets) std::printf("%s\n", name.c_str());
    return 0;
  }
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s TARGET FILE_OR_FOLDER... | --list\n", argv[0]);
    return 2;
  }
  auto it = targets.find(argv[1]);
  if (it == targets.end()) {
    std::fprintf(stderr, "unknown fuzz target '%s' (--list names them)\n", argv[1]);
    return 2;
  }
  std::vector<fs::path> inputs;
  for (int i = 2; i < argc; ++i) {
    fs::path p(argv[i]);
    if (fs::is_directory(p)) {
      std::vector<fs::path> in_dir;
      for (const auto& e : fs::directory_iterator(p))
        if (e.is_regular_file()) in_dir.push_back(e.path());
      std::sort(in_dir.begin(), in_dir.end());
      inputs.insert(inputs.end(), in_dir.begin(), in_dir.end());
    } else if (fs::is_regular_file(p)) {
      inputs.push_back(p);
    } else {
      std::fprintf(stderr, "%s: no such file or folder\n", argv[i]);
      return 2;
    }
  }
  if (inputs.empty()) {
    std::fprintf(stderr, "no inputs for target '%s'\n", argv[1]);
    return 2;
  }
  double slowest = 0.0;
  for (const fs::path& p : inputs) {
    std::ifstream f(p, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    auto t0 = std::chrono::steady_clock::now();
    it->second({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    slowest = std::max(slowest, s);
    const std::string& why = skelformer::fuzz::last_rejection();
    std::printf("ok %s (%zu bytes, %.3f s): %s%s\n", p.c_str(), bytes.size(), s, why.empty() ? "accepted" : "rejected: ",
                why.c_str());
  }
  std::printf("%zu inputs passed through %s; slowest %.3f s\n", inputs.size(), argv[1], slowest);
  return 0;
}
