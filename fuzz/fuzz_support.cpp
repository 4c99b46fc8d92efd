// Shared parts of the fuzz targets: the registry, a scratch folder per process, the options line and the
// verdict on what a parser threw (fuzz_target.h).
#include "fuzz_target.h"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"
#include "skelformer/io/keypoints2d_io.h"
#include "skelformer/keypoints/layout.h"

namespace fs = std::filesystem;

namespace skelformer::fuzz {

std::map<std::string, FuzzFn>& registry() {
  static std::map<std::string, FuzzFn> r;
  return r;
}

Registrar::Registrar(const char* name, FuzzFn fn) {
  registry()[name] = std::move(fn);
  // Readers warn about what they repair (padding, clamping); a fuzzer would print millions of such lines.
  set_log_level(LogLevel::kOff);
}

// The scratch folder of this process ("" until fresh_dir is first called).
std::string& scratch_dir() {
  static std::string dir;
  return dir;
}

std::string fresh_dir() {
  static const std::string dir = [] {
    fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    return (base / ("sf_fuzz_" + std::to_string(::getpid()))).string();
  }();
  scratch_dir() = dir;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "fuzz: cannot create the scratch folder %s: %s\n", dir.c_str(), ec.message().c_str());
    std::abort();
  }
  return dir;
}

std::string write_file(const std::string& dir, const std::string& name, std::string_view bytes) {
  fs::path p = fs::path(dir) / name;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", p.c_str());
    std::abort();
  }
  return p.string();
}

std::map<std::string, std::string> take_options(std::string_view& text) {
  std::map<std::string, std::string> options;
  constexpr std::string_view kPrefix = "#sf ";
  if (text.substr(0, kPrefix.size()) != kPrefix) return options;
  size_t eol = text.find('\n');
  std::string_view line = text.substr(kPrefix.size(), eol == std::string_view::npos ? text.npos : eol - kPrefix.size());
  text = eol == std::string_view::npos ? std::string_view() : text.substr(eol + 1);
  size_t pos = 0;
  while (pos < line.size()) {
    size_t end = line.find(' ', pos);
    if (end == std::string_view::npos) end = line.size();
    std::string_view item = line.substr(pos, end - pos);
    size_t eq = item.find('=');
    if (eq != std::string_view::npos) options[std::string(item.substr(0, eq))] = std::string(item.substr(eq + 1));
    pos = end + 1;
  }
  return options;
}

bool known_layout(const std::string& name) {
  static const std::vector<std::string> names = layout_names();
  if (std::find(names.begin(), names.end(), name) != names.end()) return true;
  last_rejection() = "skipped: unknown layout '" + name + "' in the options line";
  return false;
}

void read_keypoints2d_file(const FuzzInput& in, const std::string& file_name) {
  std::string_view text = in.text();
  auto options = take_options(text);
  const std::string path = write_file(fresh_dir(), file_name, text);
  Keypoints2DReadOptions ro;
  ro.layout = options.count("layout") ? options["layout"] : "coco17";
  if (!known_layout(ro.layout)) return;
  ro.image_width = options.count("width") ? std::atoi(options["width"].c_str()) : 0;
  ro.image_height = options.count("height") ? std::atoi(options["height"].c_str()) : 0;
  bool whole_ok = false;
  MultiViewKeypoints2D whole;
  expect_clean(path, [&] {
    whole = read_keypoints2d({path}, ro);
    whole_ok = true;
  });
  if (file_name.size() < 4 || file_name.compare(file_name.size() - 4, 4, ".npz") != 0) return;
  // The streamed read (open_keypoints2d, a block of frames at a time) must agree with the whole read: the same
  // values when that succeeds, an Error naming the file when it does not.
  bool stream_ok = false;
  MultiViewKeypoints2D streamed;
  expect_clean(path, [&] {
    streamed = read_all_blocks(*open_keypoints2d({path}, ro), 3);
    stream_ok = true;
  });
  const bool same = whole_ok && stream_ok && whole.data.size() == streamed.data.size() &&
                    std::memcmp(whole.data.data(), streamed.data.data(), 4 * whole.data.size()) == 0 &&
                    whole.person_ids == streamed.person_ids && whole.camera_names == streamed.camera_names &&
                    whole.layout == streamed.layout && whole.fps == streamed.fps;
  if (whole_ok != stream_ok || (whole_ok && !same)) {
    std::fprintf(stderr, "fuzz finding: the streamed 2D read disagrees with the whole read (%s / %s): %s\n",
                 whole_ok ? "read" : "refused", stream_ok ? "read" : "refused", last_rejection().c_str());
    std::abort();
  }
}

std::vector<std::string_view> split_parts(std::string_view text, std::string_view marker, size_t max_parts) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    size_t at = text.find(marker);
    if (at == std::string_view::npos) break;
    parts.push_back(text.substr(0, at));
    text = text.substr(at + marker.size());
  }
  parts.push_back(text);
  return parts;
}

std::string& last_rejection() {
  static std::string message;
  return message;
}

void expect_clean(const std::string& must_name, const std::function<void()>& parse) {
  last_rejection().clear();
  try {
    parse();
  } catch (const Error& e) {
    // The file the user gave, or another file of the input (a TF.js model's weight shard, an EasyMocap extri.yml).
    const std::string msg = e.what();
    if (msg.find(must_name) != std::string::npos ||
        (!scratch_dir().empty() && msg.find(scratch_dir() + "/") != std::string::npos)) {
      last_rejection() = e.what();
      return;
    }
    std::fprintf(stderr, "fuzz finding: the error does not name %s:\n  %s\n", must_name.c_str(), e.what());
    std::abort();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: %s escaped the parser instead of skelformer::Error naming %s:\n  %s\n",
                 typeid(e).name(), must_name.c_str(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz finding: a non-std exception escaped the parser of %s\n", must_name.c_str());
    std::abort();
  }
}

}  // namespace skelformer::fuzz
