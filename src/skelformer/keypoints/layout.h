// Keypoint layouts: the ordered keypoint names of each 2D/3D keypoint convention, their left/right pairs and
// skeleton edges, and the mapping between layouts by keypoint identity (the name).
//
// Known layouts (see docs/formats.md for every order):
//   coco17             COCO body (17)
//   h36m17             Human3.6M 17-joint skeleton
//   coco_wholebody133  COCO-WholeBody: body 17 + feet 6 + face 68 + left hand 21 + right hand 21
//   wholebody65        the paper's input: COCO-WholeBody without the face (body 17 + feet 6 + hands 42)
//   halpe26            Halpe body 26 (AlphaPose / RTMPose body8-halpe26)
//   body25             OpenPose BODY_25
//   body25b            OpenPose's experimental BODY_25B (as Pose2Sim uses it)
//   blazepose33        MediaPipe / BlazePose 33 landmarks
//   hand21             one hand (OpenPose / COCO-WholeBody hand order), names without a side prefix
//
// Names are the identity used for mapping: the same string means the same anatomical point in every layout.
// A keypoint a layout lacks maps to -1 and must be carried as missing (confidence 0), never as a zero point.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace skelformer {

struct KeypointLayout {
  std::string name;
  std::vector<std::string> names;             // [K]
  std::vector<std::pair<int, int>> flip_pairs;  // left/right pairs (indices, each pair once, left first)
  std::vector<std::pair<int, int>> edges;       // skeleton edges for drawing (indices)

  int size() const { return static_cast<int>(names.size()); }
  /// Index of `name`, -1 when absent.
  int index(const std::string& name) const;
  /// [K]: index of the mirrored keypoint (itself for keypoints on the mid-line).
  std::vector<int> flip_permutation() const;
};

/// The registered layout `name`; throws Error listing the known layouts when it is unknown.
const KeypointLayout& get_layout(const std::string& name);

/// Names of every registered layout, in registration order.
std::vector<std::string> layout_names();

/// [K_to]: for each keypoint of `to`, its index in `from`, or -1 when `from` lacks it.
std::vector<int> layout_mapping(const KeypointLayout& from, const KeypointLayout& to);

/// Builds a layout from names and name-pair edges. Flip pairs are derived from the names ("left_x" <->
/// "right_x") plus `extra_flip_pairs` (name pairs, for points without a side prefix such as face contours).
/// Throws Error when a name repeats or an edge/pair names an unknown keypoint.
KeypointLayout make_layout(const std::string& name, const std::vector<std::string>& names,
                           const std::vector<std::pair<std::string, std::string>>& edges,
                           const std::vector<std::pair<std::string, std::string>>& extra_flip_pairs = {});

/// hand21 with every name prefixed by "<side>_" (side = "left" or "right"), so that a single-hand detector's
/// output maps onto wholebody65 / coco_wholebody133 by name. Layout name "<side>_hand21".
KeypointLayout sided_hand_layout(const std::string& side);

/// The body parts that part-level occlusion knows: hands, left_hand, right_hand, feet, left_foot, right_foot,
/// left_side, right_side.
const std::vector<std::string>& body_part_names();

/// Indices (into `names`) of the keypoints of one body part, by name: a hand is its hand21 points
/// ("<side>_hand_root", "<side>_thumb1", ...; not the body's wrist), a foot its toes and heel (not the ankle), a
/// side every "<side>_" point except the face (eyes, ears, mouth corners). Mid-line points belong to none. Throws
/// Error for an unknown part.
std::vector<int> body_part_keypoints(const std::vector<std::string>& names, const std::string& part);

}  // namespace skelformer
