// Logging and progress reporting. Library code never prints directly: it logs through these functions
// (stderr, via spdlog) and reports long loops through Progress.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace skelformer {

enum class LogLevel { kDebug, kInfo, kWarn, kError, kOff };

/// Sets the global level (default kInfo; SKELFORMER_LOG=debug|info|warn|error|off overrides at start-up).
void set_log_level(LogLevel level);
LogLevel log_level();

void log_debug(const std::string& msg);
void log_info(const std::string& msg);
void log_warn(const std::string& msg);
void log_error(const std::string& msg);

/// Progress of one stage on stderr: "stage  count/total  rate unit/s  ETA", redrawn at most every
/// `min_interval_s` seconds (a line per update when stderr is not a terminal, throttled harder), and a final
/// line from finish(). Silent when the log level is above kInfo.
///
///   Progress p("triangulate", frames, "frames");
///   for (...) { ...; p.advance(); }
///   p.finish();
class Progress {
 public:
  Progress(std::string stage, int64_t total, std::string unit = "items", double min_interval_s = 0.25);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Adds `n` to the count; draws when the interval has passed. `extra` is appended (e.g. "loss 0.12").
  void advance(int64_t n = 1, const std::string& extra = "");
  /// Sets the count absolutely.
  void set(int64_t count, const std::string& extra = "");
  /// Starts the count at `count` (work done before, e.g. a resumed run): rate and ETA count only what follows.
  void resume_at(int64_t count);
  /// Draws the final line (idempotent; also called by the destructor).
  void finish(const std::string& extra = "");

  int64_t count() const { return count_; }
  double elapsed_s() const;

 private:
  void draw(bool final_line, const std::string& extra);

  std::string stage_, unit_;
  int64_t total_ = 0, count_ = 0, base_ = 0;
  double min_interval_s_;
  bool tty_ = false, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace skelformer
