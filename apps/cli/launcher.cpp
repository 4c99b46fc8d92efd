// skelformer: the command-line entry point, which loads no LibTorch. `solve` runs here when the request allows
// it (the transformer solver on the CPU with the cached default body and no --vertices: solve_flags.h), so it
// starts in hundredths of a second instead of the ~0.65 s LibTorch's libraries take to load. Every other command,
// and every solve request that needs LibTorch, is handed to skelformer-libtorch (the CLI with every command, built
// beside this program) with the same arguments: this process is replaced by it (execv), so its output, exit
// code and signals are the command's own.
#include <omp.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "command.h"
#include "solve_flags.h"
#include "skelformer/core/allocator.h"
#include "skelformer/core/check.h"
#include "skelformer/core/log.h"

namespace {

// The same rule as the CLI's: every core unless the user chose (OMP_NUM_THREADS or SKELFORMER_THREADS).
void init_threads() {
  const char* sf = std::getenv("SKELFORMER_THREADS");
  if (sf && std::atoi(sf) > 0) {
    omp_set_num_threads(std::atoi(sf));
  } else if (!std::getenv("OMP_NUM_THREADS")) {
    omp_set_num_threads(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  }
}

// skelformer-libtorch in this executable's directory.
std::string libtorch_cli_path() {
  char self[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n <= 0) return "skelformer-libtorch";  // then execvp looks it up on PATH
  std::string dir(self, static_cast<size_t>(n));
  return dir.substr(0, dir.find_last_of('/') + 1) + "skelformer-libtorch";
}

int hand_over(char** argv) {
  const std::string path = libtorch_cli_path();
  execvp(path.c_str(), argv);  // returns only on failure
  std::fprintf(stderr, "skelformer: cannot run %s: %s\n", path.c_str(), std::strerror(errno));
  return 127;
}

// `solve` without LibTorch; -1 when the request needs LibTorch.
int solve_here(const std::vector<std::string>& args) {
  CLI::App app{skelformer::cli::SolveFlags::description()};
  skelformer::cli::SolveFlags flags;
  flags.add_to(&app);
  if (int rc = skelformer::cli::parse_args(app, args); rc >= 0) return rc;
  flags.check();
  if (!flags.runtime_can_solve(nullptr)) return -1;
  return skelformer::cli::run_solve_without_libtorch(flags);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "solve") == 0) {
    skelformer::keep_freed_memory();
    init_threads();
    const std::vector<std::string> args(argv + 2, argv + argc);
    const int rc = skelformer::cli::run_guarded([&] { return solve_here(args); });
    if (rc >= 0) return rc;
  }
  return hand_over(argv);
}
