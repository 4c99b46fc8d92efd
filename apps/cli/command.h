// The CLI's command table. Each apps/cli/<command>.cpp registers itself with a static
//   SF_REGISTER_COMMAND(name, "one-line help", run_fn);
// where run_fn(std::vector<std::string> args) parses its own options (CLI11) and returns an exit code.
// Commands hold no algorithms: they parse, validate, call library functions and write files.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace skelformer::cli {

using CommandFn = std::function<int(const std::vector<std::string>& args)>;

struct Command {
  std::string name, help;
  CommandFn run;
};

std::vector<Command>& command_table();

struct CommandRegistrar {
  CommandRegistrar(std::string name, std::string help, CommandFn fn) {
    command_table().push_back({std::move(name), std::move(help), std::move(fn)});
  }
};

/// Parses `args` (without the program/command names) with `app`; returns -1 on success, else the exit code
/// to return (0 for --help, 2 for a parse error, message printed).
int parse_args(CLI::App& app, const std::vector<std::string>& args);

/// fn's exit code; an Error it throws (bad input) is logged and gives 1, any other exception 3.
int run_guarded(const std::function<int()>& fn);

}  // namespace skelformer::cli

#define SF_CONCAT_INNER(a, b) a##b
#define SF_CONCAT(a, b) SF_CONCAT_INNER(a, b)
#define SF_REGISTER_COMMAND(name, help, fn) \
  static ::skelformer::cli::CommandRegistrar SF_CONCAT(sf_command_, __LINE__)(name, help, fn)
