// The SkelFormer weights file read without LibTorch: its metadata and the network's arrays (format 2,
// "skelformer-ik-weights-2"; the layout is documented in ik/weights.h, which builds the LibTorch network from
// what this reads). Also the checks that tie weights to a body, and the default weights' lookup.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "skelformer/core/npy.h"
#include "skelformer/io/body_arrays.h"
#include "skelformer/runtime/skelformer_options.h"

namespace skelformer {

struct WeightsMeta {
  SkelFormerOptions options;
  std::string layout = "wholebody65";
  std::string body_name;
  std::string body_fingerprint;
  std::vector<int64_t> parents;
  std::string info;
};

struct WeightsFile {
  WeightsMeta meta;
  /// The network's parameters and buffers by LibTorch name ("encoder.0.ffn.0.weight"; the file's "model/"
  /// prefix removed), each float32 and finite. Which names and shapes the options need is the network's to check.
  std::map<std::string, NpyArray> arrays;
};

/// Reads a format-2 weights file; throws Error naming the file (and the array) when it does not exist, is a
/// LibTorch archive (format 1, with the command that converts it), is damaged, lacks metadata, has a bad
/// kinematic tree, or holds a network array that is not float32 or not finite.
WeightsFile read_weights_file(const std::string& path);

/// True when `path` is a zip whose first member is not an .npy array (a LibTorch archive, e.g. format 1).
bool is_libtorch_archive(const std::string& path);

/// A short hex digest of a body's skeleton and rest shape: J, V, S, parents and the rest joints [J, 3] (metres)
/// rounded to 0.1 mm. Equal digests mean the same skeleton and rest joints.
std::string body_fingerprint(int64_t J, int64_t V, int64_t S, const std::vector<int64_t>& parents,
                             const std::vector<double>& rest_joints);
/// The same for plain body arrays (rest joints J_regressor @ v_template).
std::string body_fingerprint(const BodyArrays& body);

/// Checks that weights fit a body; throws Error with the mismatch (joints, kinematic tree, shape components,
/// missing keypoint regressor for the layout or another keypoint count). A different rest shape (fingerprint)
/// with the same structure only logs a warning.
void check_weights_compatible(const WeightsMeta& meta, const BodyArrays& body, const std::string& weights_path);

/// Default weights lookup: `explicit_path` if given, else $SKELFORMER_WEIGHTS, else
/// <source_dir>/weights/<kDefaultWeightsFile>. Throws Error naming the places searched when none exists.
std::string resolve_weights_path(const std::string& explicit_path, const std::string& source_dir);

/// The shipped weights' file name (cpu preset, default body, wholebody65).
constexpr const char* kDefaultWeightsFile = "skelformer_cpu_default_wholebody65.npz";

}  // namespace skelformer
