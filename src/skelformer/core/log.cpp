#include "skelformer/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace skelformer {
namespace {

LogLevel initial_level() {
  const char* env = std::getenv("SKELFORMER_LOG");
  if (!env) return LogLevel::kInfo;
  if (!std::strcmp(env, "debug")) return LogLevel::kDebug;
  if (!std::strcmp(env, "warn")) return LogLevel::kWarn;
  if (!std::strcmp(env, "error")) return LogLevel::kError;
  if (!std::strcmp(env, "off")) return LogLevel::kOff;
  return LogLevel::kInfo;
}

LogLevel& level_ref() {
  static LogLevel level = initial_level();
  return level;
}

spdlog::logger& logger() {
  static std::shared_ptr<spdlog::logger> l = [] {
    auto lg = spdlog::stderr_color_mt("skelformer");
    lg->set_pattern("[%^%l%$] %v");
    lg->set_level(spdlog::level::trace);
    return lg;
  }();
  return *l;
}

std::string format_duration(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  auto t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%02ld:%02ld", t / 60, t % 60);
  return buf;
}

}  // namespace

void set_log_level(LogLevel level) { level_ref() = level; }
LogLevel log_level() { return level_ref(); }

void log_debug(const std::string& msg) {
  if (level_ref() <= LogLevel::kDebug) logger().debug(msg);
}
void log_info(const std::string& msg) {
  if (level_ref() <= LogLevel::kInfo) logger().info(msg);
}
void log_warn(const std::string& msg) {
  if (level_ref() <= LogLevel::kWarn) logger().warn(msg);
}
void log_error(const std::string& msg) {
  if (level_ref() <= LogLevel::kError) logger().error(msg);
}

Progress::Progress(std::string stage, int64_t total, std::string unit, double min_interval_s)
    : stage_(std::move(stage)), unit_(std::move(unit)), total_(total), min_interval_s_(min_interval_s) {
  tty_ = isatty(fileno(stderr));
  if (!tty_) min_interval_s_ = std::max(min_interval_s_, 5.0);
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::advance(int64_t n, const std::string& extra) { set(count_ + n, extra); }

void Progress::resume_at(int64_t count) { count_ = base_ = count; }

void Progress::set(int64_t count, const std::string& extra) {
  count_ = count;
  auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_draw_).count() >= min_interval_s_) {
    last_draw_ = now;
    draw(false, extra);
  }
}

void Progress::finish(const std::string& extra) {
  if (finished_) return;
  finished_ = true;
  draw(true, extra);
}

void Progress::draw(bool final_line, const std::string& extra) {
  if (level_ref() > LogLevel::kInfo) return;
  double el = elapsed_s();
  double rate = el > 0 ? (count_ - base_) / el : 0.0;
  std::string bar;
  if (total_ > 0) {
    int width = 24;
    int filled = static_cast<int>(width * std::min<double>(1.0, double(count_) / double(total_)));
    bar = "[" + std::string(filled, '#') + std::string(width - filled, '.') + "] ";
  }
  std::string eta = total_ > 0 && rate > 0 ? format_duration((total_ - count_) / rate) : "--:--";
  std::string line = total_ > 0
                         ? fmt::format("{:<12} {}{}/{} {} {:.1f} {}/s elapsed {} ETA {}", stage_, bar, count_,
                                       total_, unit_, rate, unit_, format_duration(el), final_line ? "00:00" : eta)
                         : fmt::format("{:<12} {} {} {:.1f} {}/s elapsed {}", stage_, count_, unit_, rate, unit_,
                                       format_duration(el));
  if (!extra.empty()) line += "  " + extra;
  if (tty_)
    std::fprintf(stderr, "\r\033[K%s%s", line.c_str(), final_line ? "\n" : "");
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

}  // namespace skelformer
