// Fuzz targets of the project's file parsers (docs/fuzzing.md).
//
// A target is a function of one input (bytes) that feeds them to one parser entry point, as a user's file
// would reach it, and returns normally when the parser either accepts the input or rejects it with
// skelformer::Error naming the file. Anything else aborts the process, which the fuzzer or the replay test
// reports as a finding:
//   - an exception that is not skelformer::Error (a std::out_of_range, a JSON library's type_error, c10::Error,
//     std::bad_alloc ...): the user would see a message that does not say which file or field is wrong;
//   - a skelformer::Error whose message names no file of the input;
//   - a crash, a hang, a sanitizer report or an allocation above the fuzzer's limit (the drivers' business).
//
// Each fuzz_<name>.cpp defines one target with SF_FUZZ_TARGET(<name>) { ... } over `const FuzzInput& in`.
// The same files build two drivers (fuzz/CMakeLists.txt): one libFuzzer executable per target
// (-DSKELFORMER_FUZZ=ON, clang) and one replay executable holding every target, which runs committed inputs
// through them (the ctest fuzz_replay_<name>).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace skelformer::fuzz {

struct FuzzInput {
  const uint8_t* data = nullptr;
  size_t size = 0;
  std::string_view text() const { return {reinterpret_cast<const char*>(data), size}; }
};

using FuzzFn = std::function<void(const FuzzInput&)>;

/// Every target linked into this executable, by name.
std::map<std::string, FuzzFn>& registry();

struct Registrar {
  Registrar(const char* name, FuzzFn fn);
};

/// A fresh, empty folder for one input (under /dev/shm when it exists, else $TMPDIR): every call removes what
/// the previous input left and returns the same path, "<base>/sf_fuzz_<pid>".
std::string fresh_dir();

/// Writes `bytes` to `<dir>/<name>` (creating sub-folders) and returns the path.
std::string write_file(const std::string& dir, const std::string& name, std::string_view bytes);

/// The input's optional first line "#sf key=value key=value\n": the options a user would give on the command
/// line beside the file (layout, image size ...). Returns the options and the rest of the input.
std::map<std::string, std::string> take_options(std::string_view& text);

/// True when `name` is a registered keypoint layout. A layout given in the options line stands for a command-line
/// argument, which the CLI checks before any file is read: inputs naming an unknown one are skipped.
bool known_layout(const std::string& name);

/// The 2D keypoint targets that read one file (MMPose/COCO/MediaPipe JSON, CSV, npz): writes the input (after its
/// options line "#sf layout=<name> width=<px> height=<px>", default coco17) as `file_name` and reads it. An npz is
/// also read as a stream (open_keypoints2d, 3 frames a block), which must agree with the whole read.
void read_keypoints2d_file(const FuzzInput& in, const std::string& file_name);

/// Splits `text` at each occurrence of `marker` (a line of its own in the seeds, e.g. "\n#file\n").
std::vector<std::string_view> split_parts(std::string_view text, std::string_view marker, size_t max_parts);

/// Runs `parse`; returns normally when it returns or throws skelformer::Error whose message contains
/// `must_name` (the file or folder the user gave) or another file of the input (in fresh_dir()). Anything else
/// prints what happened and aborts.
void expect_clean(const std::string& must_name, const std::function<void()>& parse);

/// The message of the last input's clean rejection, "" when the parser accepted it (the replay prints it).
std::string& last_rejection();

}  // namespace skelformer::fuzz

#define SF_FUZZ_CONCAT2(a, b) a##b
#define SF_FUZZ_CONCAT(a, b) SF_FUZZ_CONCAT2(a, b)
#define SF_FUZZ_TARGET(name)                                                                      \
  static void SF_FUZZ_CONCAT(sf_fuzz_, name)(const ::skelformer::fuzz::FuzzInput& in);           \
  static const ::skelformer::fuzz::Registrar SF_FUZZ_CONCAT(sf_fuzz_registrar_, name)(           \
      #name, &SF_FUZZ_CONCAT(sf_fuzz_, name));                                                    \
  static void SF_FUZZ_CONCAT(sf_fuzz_, name)(const ::skelformer::fuzz::FuzzInput& in)
