// SkelFormer weight files: the network's parameters and buffers (incl. the mean pose) plus the metadata that
// ties them to a body and a keypoint layout. One npz file (core/npy.h), readable with numpy.
//
// Format 2 ("skelformer-ik-weights-2"), the arrays of the npz:
//   format            0-d string "skelformer-ik-weights-2"
//   options           0-d string, the SkelFormerOptions JSON
//   layout            0-d string, the input keypoint layout ("wholebody65")
//   body_name         0-d string; body_fingerprint 0-d string (see body_fingerprint)
//   info              0-d string, free text (data, iterations, ...)
//   parents           [J] int64, the output skeleton's kinematic tree
//   model/<name>      every parameter and buffer of the network under its LibTorch name (e.g.
//                     "model/encoder.0.ffn.0.weight"), float32, the module's shape
// Stored uncompressed, in key order, with fixed zip timestamps: the same network gives the same bytes.
// Format 1 (before 2026-12-18) was a LibTorch archive; load_skelformer_weights refuses it with the command that
// converts it (load_legacy_skelformer_weights), because LibTorch's archive reader trusts the file it is given.
#pragma once

#include <string>
#include <vector>

#include "skelformer/body/body_model.h"
#include "skelformer/ik/skeletal_transformer.h"
#include "skelformer/runtime/weights_file.h"  // WeightsMeta, the file's reader, the default weights' lookup

namespace skelformer {

struct LoadedWeights {
  SkelFormer model{nullptr};
  WeightsMeta meta;
};

/// A short hex digest of the body's skeleton and rest shape: parents, J, V, S and the rest joints rounded to
/// 0.1 mm. Equal digests mean the same skeleton and rest joints.
std::string body_fingerprint(const BodyModel& body);

/// Writes format 2 atomically.
void save_skelformer_weights(const std::string& path, SkelFormer& model, const WeightsMeta& meta);
/// Reads a format-2 weights file; throws Error naming the file (and the array) when it is not one, is damaged,
/// or its arrays do not match the network its options describe (missing, extra, wrong shape or dtype, NaN/Inf).
LoadedWeights load_skelformer_weights(const std::string& path);
/// Reads a format-1 file (a LibTorch archive) for conversion (`skelformer data upgrade-weights`). Every zip
/// member's CRC is checked first, but a file crafted to pass them can still crash LibTorch's TorchScript
/// parser: use this on files you made, not on files from elsewhere.
LoadedWeights load_legacy_skelformer_weights(const std::string& path);

/// Checks that weights fit a body and an input layout; throws Error with the mismatch (joints, kinematic tree,
/// shape components, missing keypoint regressor for the layout). A different rest shape (fingerprint) with the
/// same structure only logs a warning: the model still works, with the accuracy of a body it was not trained on.
void check_weights_compatible(const WeightsMeta& meta, const BodyModel& body, const std::string& weights_path);

}  // namespace skelformer
