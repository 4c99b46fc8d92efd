// SkelFormerOptions: the architecture of the skeletal transformer (paper Sec. 3.2 and 4.3), with the presets
// `paper` (the published configuration) and `cpu` (the shipped, CPU-trainable one), and JSON config files.
//
// A config file is a JSON object; "preset" (optional) picks the starting point and every other key overrides
// one field, e.g. {"preset": "cpu", "hidden": 96, "kinematic_distance": "off"}. Unknown keys are errors.
#pragma once

#include <string>
#include <vector>

namespace skelformer {

struct SkelFormerOptions {
  std::string preset = "cpu";   // name of the preset this came from (informational)
  int num_keypoints = 65;       // K: input keypoints (the layout's size; wholebody65 by default)
  int num_joints = 52;          // J: output joint rotations (SMPL+H)
  int num_betas = 16;           // S: output shape parameters
  int id_embedding = 64;        // size of the joint-ID embeddings (encoder input and decoder queries)
  int hidden = 128;             // transformer width
  int heads = 8;                // attention heads (hidden % heads == 0)
  int ffn = 1024;               // feed-forward width inside every block
  int encoder_blocks = 2;       // joint encoder blocks (self-attention + FFN)
  int pose_blocks = 2;          // pose decoder blocks (masked self-attention + cross-attention + FFN)
  int shape_blocks = 2;         // shape decoder blocks (cross-attention + FFN, one query)
  int head_hidden = 1024;       // width of the residual output heads
  int head_blocks = 1;          // residual blocks (two linear layers each) in each head
  int kinematic_distance = 4;   // decoder self-attention: joints attend to joints at tree distance < d; 0 = off
  double dropout = 0.0;         // dropout inside the blocks (training only)
  bool canonical_frame = true;  // rotate the input into the torso's frame first (canonical_frame.h)
  bool global_rotations = false; // the head predicts each joint's rotation in the (canonical) body frame,
                                 // G = G_m dG, and local ones follow from the tree; false = local (paper)
  bool per_joint_head = false;   // the pose head has its own weights for every joint (same multiply-adds,
                                 // J times the head's parameters); false = one head shared by the joints (paper)
  bool per_joint_ffn = false;    // the pose decoder's feed-forward layers have their own weights per joint
                                 // (same multiply-adds); false = shared (paper)

  /// Throws Error naming `what` for a non-positive size, hidden % heads != 0, negative distance, ...
  void validate(const std::string& what) const;
  /// One-line JSON of every field (stored in weight files).
  std::string to_json() const;
  /// Parses a JSON object as written by to_json() or as a config file (see above). `what` names the source.
  static SkelFormerOptions from_json(const std::string& json, const std::string& what);
};

/// "paper" or "cpu" (also "tiny", used by the unit tests); throws Error listing the presets otherwise.
SkelFormerOptions skelformer_preset(const std::string& name);
std::vector<std::string> skelformer_preset_names();

/// A preset name, or a path to a JSON config file (see above).
SkelFormerOptions load_skelformer_options(const std::string& preset_or_path);

}  // namespace skelformer
