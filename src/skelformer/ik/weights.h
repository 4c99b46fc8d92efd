// SkelFormer weight files: the network's parameters and buffers (incl. the mean pose) plus the metadata that
// ties them to a body and a keypoint layout. LibTorch archive (torch::serialize), one file.
//
// Stored keys: "format" = "skelformer-ik-weights-1", "options" (SkelFormerOptions JSON), "layout" (input layout
// name), "body_name", "body_fingerprint" (see body_fingerprint), "parents" [J] int64, "info" (free text: data,
// iterations, ...), and the module under "model".
#pragma once

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/ik/skeletal_transformer.h"

namespace skelformer {

struct WeightsMeta {
  SkelFormerOptions options;
  std::string layout = "wholebody65";
  std::string body_name;
  std::string body_fingerprint;
  std::vector<int64_t> parents;
  std::string info;
};

struct LoadedWeights {
  SkelFormer model{nullptr};
  WeightsMeta meta;
};

/// A short hex digest of the body's skeleton and rest shape: parents, J, V, S and the rest joints rounded to
/// 0.1 mm. Equal digests mean the same skeleton and rest joints.
std::string body_fingerprint(const BodyModel& body);

/// Writes atomically.
void save_skelformer_weights(const std::string& path, SkelFormer& model, const WeightsMeta& meta);
/// Reads a weights file; throws Error naming the file when it is not one (or is damaged).
LoadedWeights load_skelformer_weights(const std::string& path);

/// Checks that weights fit a body and an input layout; throws Error with the mismatch (joints, kinematic tree,
/// shape components, missing keypoint regressor for the layout). A different rest shape (fingerprint) with the
/// same structure only logs a warning: the model still works, with the accuracy of a body it was not trained on.
void check_weights_compatible(const WeightsMeta& meta, const BodyModel& body, const std::string& weights_path);

/// Default weights lookup: `explicit_path` if given, else $SKELFORMER_WEIGHTS, else
/// <source_dir>/weights/<kDefaultWeightsFile>. Throws Error naming the places searched when none exists.
std::string resolve_weights_path(const std::string& explicit_path, const std::string& source_dir);

/// The shipped weights' file name (cpu preset, default body, wholebody65).
constexpr const char* kDefaultWeightsFile = "skelformer_cpu_default_wholebody65.pt";

}  // namespace skelformer
