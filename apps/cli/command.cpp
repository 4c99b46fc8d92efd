// parse_args and run_guarded (command.h): shared by the CLI's commands and the launcher's solve.
#include "command.h"

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"

namespace skelformer::cli {

int parse_args(CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> rev(args.rbegin(), args.rend());  // CLI11 takes reversed vectors
  try {
    app.parse(rev);
  } catch (const CLI::ParseError& e) {
    // --help / --version print and succeed; every other parse error (unknown flag, missing or bad value) prints
    // CLI11's message and exits with 2, the usual code for a usage error (CLI11's own codes reach 100+).
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return -1;
}

int run_guarded(const std::function<int()>& fn) {
  try {
    return fn();
  } catch (const Error& e) {
    log_error(e.what());
    return 1;
  } catch (const std::exception& e) {
    log_error(std::string("unexpected failure: ") + e.what());
    return 3;
  }
}

}  // namespace skelformer::cli
