#include "skelformer/keypoints/layout.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "skelformer/core/check.h"

namespace skelformer {

using NamePairs = std::vector<std::pair<std::string, std::string>>;
using Names = std::vector<std::string>;

int KeypointLayout::index(const std::string& n) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == n) return static_cast<int>(i);
  return -1;
}

std::vector<int> KeypointLayout::flip_permutation() const {
  std::vector<int> perm(names.size());
  for (size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<int>(i);
  for (const auto& [a, b] : flip_pairs) {
    perm[a] = b;
    perm[b] = a;
  }
  return perm;
}

namespace {

// Mirrors a side-prefixed name: "left_x" -> "right_x" and back; "" when the name has no side.
std::string mirrored_name(const std::string& n) {
  if (n.rfind("left_", 0) == 0) return "right_" + n.substr(5);
  if (n.rfind("right_", 0) == 0) return "left_" + n.substr(6);
  return "";
}

}  // namespace

KeypointLayout make_layout(const std::string& name, const Names& names, const NamePairs& edges,
                           const NamePairs& extra_flip_pairs) {
  KeypointLayout l;
  l.name = name;
  l.names = names;
  std::set<std::string> seen;
  for (const auto& n : names) SF_THROW_IF(!seen.insert(n).second, "layout {}: keypoint name '{}' repeats", name, n);
  auto idx = [&](const std::string& n, const char* what) {
    int i = l.index(n);
    SF_THROW_IF(i < 0, "layout {}: {} names unknown keypoint '{}'", name, what, n);
    return i;
  };
  for (const auto& [a, b] : edges) l.edges.emplace_back(idx(a, "an edge"), idx(b, "an edge"));
  for (int i = 0; i < l.size(); ++i) {
    if (names[i].rfind("left_", 0) != 0) continue;
    int j = l.index(mirrored_name(names[i]));
    if (j >= 0) l.flip_pairs.emplace_back(i, j);
  }
  for (const auto& [a, b] : extra_flip_pairs) l.flip_pairs.emplace_back(idx(a, "a flip pair"), idx(b, "a flip pair"));
  return l;
}

namespace {

// ---- shared name lists -------------------------------------------------------------------------------
const Names kBody17 = {"nose",       "left_eye",       "right_eye",  "left_ear",    "right_ear",
                       "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist",
                       "right_wrist", "left_hip",      "right_hip",  "left_knee",   "right_knee",
                       "left_ankle",  "right_ankle"};
const Names kFeet6 = {"left_big_toe",  "left_small_toe",  "left_heel",
                      "right_big_toe", "right_small_toe", "right_heel"};
const Names kHandParts = {"hand_root", "thumb1",  "thumb2",  "thumb3",  "thumb4",  "index1", "index2",
                          "index3",    "index4",  "middle1", "middle2", "middle3", "middle4", "ring1",
                          "ring2",     "ring3",   "ring4",   "pinky1",  "pinky2",  "pinky3",  "pinky4"};

Names prefixed(const Names& parts, const std::string& prefix) {
  Names out;
  for (const auto& p : parts) out.push_back(prefix + p);
  return out;
}

Names concat(std::initializer_list<Names> lists) {
  Names out;
  for (const auto& l : lists) out.insert(out.end(), l.begin(), l.end());
  return out;
}

NamePairs concat(std::initializer_list<NamePairs> lists) {
  NamePairs out;
  for (const auto& l : lists) out.insert(out.end(), l.begin(), l.end());
  return out;
}

// Pairs for both sides from side-less suffixes: {"shoulder","elbow"} -> left_shoulder-left_elbow, right_...
NamePairs both_sides(const NamePairs& suffix_pairs) {
  NamePairs out;
  for (const char* s : {"left_", "right_"})
    for (const auto& [a, b] : suffix_pairs) out.emplace_back(s + a, s + b);
  return out;
}

const NamePairs kLimbEdges = both_sides({{"shoulder", "elbow"}, {"elbow", "wrist"}, {"hip", "knee"},
                                         {"knee", "ankle"}});
const NamePairs kFaceEdges = concat({{{"nose", "left_eye"}, {"nose", "right_eye"}},
                                     both_sides({{"eye", "ear"}})});
const NamePairs kCocoTorso = concat({{{"left_shoulder", "right_shoulder"}, {"left_hip", "right_hip"}},
                                     both_sides({{"shoulder", "hip"}, {"ear", "shoulder"}})});
const NamePairs kCocoBodyEdges = concat({kLimbEdges, kFaceEdges, kCocoTorso});
const NamePairs kFeetEdges = both_sides({{"ankle", "big_toe"}, {"ankle", "small_toe"}, {"ankle", "heel"}});

NamePairs hand_edges(const std::string& prefix) {
  NamePairs out;
  for (const char* f : {"thumb", "index", "middle", "ring", "pinky"}) {
    out.emplace_back(prefix + "hand_root", prefix + f + "1");
    for (int k = 1; k < 4; ++k)
      out.emplace_back(prefix + f + std::to_string(k), prefix + f + std::to_string(k + 1));
  }
  return out;
}

// 68-point face (iBUG 300-W order, as COCO-WholeBody): face_0 .. face_67 and their mirror pairs.
Names face68_names() {
  Names out;
  for (int i = 0; i < 68; ++i) out.push_back("face_" + std::to_string(i));
  return out;
}

NamePairs face68_flip_pairs() {
  std::vector<std::pair<int, int>> p;
  for (int i = 0; i < 8; ++i) p.emplace_back(i, 16 - i);        // jaw
  for (int i = 0; i < 5; ++i) p.emplace_back(17 + i, 26 - i);   // eyebrows
  p.insert(p.end(), {{31, 35}, {32, 34}});                      // nostrils
  p.insert(p.end(), {{36, 45}, {37, 44}, {38, 43}, {39, 42}, {40, 47}, {41, 46}});  // eyes
  p.insert(p.end(), {{48, 54}, {49, 53}, {50, 52}, {55, 59}, {56, 58}, {60, 64}, {61, 63}, {65, 67}});  // mouth
  NamePairs out;
  for (auto [a, b] : p) out.emplace_back("face_" + std::to_string(a), "face_" + std::to_string(b));
  return out;
}

NamePairs face68_edges() {
  NamePairs out;
  auto chain = [&](int a, int b, bool closed) {
    for (int i = a; i < b; ++i) out.emplace_back("face_" + std::to_string(i), "face_" + std::to_string(i + 1));
    if (closed) out.emplace_back("face_" + std::to_string(b), "face_" + std::to_string(a));
  };
  chain(0, 16, false);
  chain(17, 21, false);
  chain(22, 26, false);
  chain(27, 30, false);
  chain(31, 35, false);
  chain(36, 41, true);
  chain(42, 47, true);
  chain(48, 59, true);
  chain(60, 67, true);
  return out;
}

std::vector<KeypointLayout> build_registry() {
  std::vector<KeypointLayout> r;
  const Names left_hand = prefixed(kHandParts, "left_"), right_hand = prefixed(kHandParts, "right_");
  const NamePairs hands_edges = concat({hand_edges("left_"), hand_edges("right_"),
                                        {{"left_wrist", "left_hand_root"}, {"right_wrist", "right_hand_root"}}});

  r.push_back(make_layout("coco17", kBody17, kCocoBodyEdges));

  r.push_back(make_layout(
      "h36m17",
      {"pelvis", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle", "spine",
       "thorax", "neck", "head_top", "left_shoulder", "left_elbow", "left_wrist", "right_shoulder",
       "right_elbow", "right_wrist"},
      concat({both_sides({{"hip", "knee"}, {"knee", "ankle"}, {"shoulder", "elbow"}, {"elbow", "wrist"}}),
              {{"left_shoulder", "thorax"}, {"right_shoulder", "thorax"}, {"pelvis", "left_hip"}, {"pelvis", "right_hip"}, {"pelvis", "spine"}, {"spine", "thorax"},
               {"thorax", "neck"}, {"neck", "head_top"}}})));

  r.push_back(make_layout("coco_wholebody133", concat({kBody17, kFeet6, face68_names(), left_hand, right_hand}),
                          concat({kCocoBodyEdges, kFeetEdges, face68_edges(), hands_edges}),
                          face68_flip_pairs()));

  r.push_back(make_layout("wholebody65", concat({kBody17, kFeet6, left_hand, right_hand}),
                          concat({kCocoBodyEdges, kFeetEdges, hands_edges})));

  r.push_back(make_layout(
      "halpe26",
      concat({kBody17, {"head_top", "neck", "mid_hip", "left_big_toe", "right_big_toe", "left_small_toe",
                        "right_small_toe", "left_heel", "right_heel"}}),
      concat({kLimbEdges, kFaceEdges, kFeetEdges,
              both_sides({{"shoulder", "hip"}}),
              {{"neck", "left_shoulder"}, {"neck", "right_shoulder"}, {"neck", "nose"}, {"head_top", "nose"},
               {"neck", "mid_hip"}, {"mid_hip", "left_hip"}, {"mid_hip", "right_hip"}}})));

  r.push_back(make_layout(
      "body25",
      {"nose", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
       "left_wrist", "mid_hip", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
       "right_eye", "left_eye", "right_ear", "left_ear", "left_big_toe", "left_small_toe", "left_heel",
       "right_big_toe", "right_small_toe", "right_heel"},
      concat({kLimbEdges, kFaceEdges,
              both_sides({{"ankle", "big_toe"}, {"big_toe", "small_toe"}, {"ankle", "heel"}}),
              {{"neck", "left_shoulder"}, {"neck", "right_shoulder"}, {"neck", "nose"}, {"neck", "mid_hip"},
               {"mid_hip", "left_hip"}, {"mid_hip", "right_hip"}}})));

  r.push_back(make_layout(
      "body25b",
      concat({kBody17, {"neck", "head_top", "left_big_toe", "left_small_toe", "left_heel", "right_big_toe",
                        "right_small_toe", "right_heel"}}),
      concat({kLimbEdges, kFaceEdges,
              both_sides({{"ankle", "big_toe"}, {"big_toe", "small_toe"}, {"ankle", "heel"}, {"shoulder", "hip"}}),
              {{"neck", "left_shoulder"}, {"neck", "right_shoulder"}, {"neck", "nose"}, {"neck", "head_top"},
               {"left_hip", "right_hip"}}})));

  r.push_back(make_layout(
      "blazepose33",
      {"nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
       "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
       "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky1",
       "right_pinky1", "left_index1", "right_index1", "left_thumb2", "right_thumb2", "left_hip", "right_hip",
       "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel", "right_heel", "left_big_toe",
       "right_big_toe"},
      concat({kLimbEdges, kCocoTorso,
              both_sides({{"eye_inner", "eye"}, {"eye", "eye_outer"}, {"eye_outer", "ear"}, {"ankle", "heel"},
                          {"heel", "big_toe"}, {"ankle", "big_toe"}, {"wrist", "pinky1"}, {"wrist", "index1"},
                          {"pinky1", "index1"}, {"wrist", "thumb2"}}),
              {{"nose", "left_eye_inner"}, {"nose", "right_eye_inner"}, {"mouth_left", "mouth_right"}}})));

  r.push_back(make_layout("hand21", kHandParts, hand_edges("")));
  return r;
}

const std::vector<KeypointLayout>& registry() {
  static const std::vector<KeypointLayout> r = build_registry();
  return r;
}

}  // namespace

const KeypointLayout& get_layout(const std::string& name) {
  for (const auto& l : registry())
    if (l.name == name) return l;
  std::string known;
  for (const auto& l : registry()) known += (known.empty() ? "" : ", ") + l.name;
  SF_THROW("unknown keypoint layout '{}' (known layouts: {})", name, known);
}

std::vector<std::string> layout_names() {
  std::vector<std::string> out;
  for (const auto& l : registry()) out.push_back(l.name);
  return out;
}

std::vector<int> layout_mapping(const KeypointLayout& from, const KeypointLayout& to) {
  std::vector<int> m(to.names.size());
  for (size_t i = 0; i < m.size(); ++i) m[i] = from.index(to.names[i]);
  return m;
}

KeypointLayout sided_hand_layout(const std::string& side) {
  SF_THROW_IF(side != "left" && side != "right", "sided_hand_layout: side must be 'left' or 'right', got '{}'",
              side);
  const std::string p = side + "_";
  return make_layout(side + "_hand21", prefixed(kHandParts, p), hand_edges(p));
}

const std::vector<std::string>& body_part_names() {
  static const std::vector<std::string> parts = {"hands",     "left_hand",  "right_hand", "feet",
                                                 "left_foot", "right_foot", "left_side",  "right_side"};
  return parts;
}

std::vector<int> body_part_keypoints(const std::vector<std::string>& names, const std::string& part) {
  const auto& known = body_part_names();
  SF_THROW_IF(std::find(known.begin(), known.end(), part) == known.end(),
              "unknown body part '{}' (expected one of: {})", part, fmt::join(known, ", "));
  auto starts = [](const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; };
  auto ends = [](const std::string& s, const std::string& e) {
    return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
  };
  const bool any_side = part == "hands" || part == "feet";
  const std::string side = any_side ? "" : part.substr(0, part.find('_') + 1);  // "left_" | "right_"
  std::vector<int> out;
  for (size_t i = 0; i < names.size(); ++i) {
    const auto& n = names[i];
    std::string rest;
    if (starts(n, "left_")) rest = n.substr(5);
    else if (starts(n, "right_")) rest = n.substr(6);
    else continue;  // mid-line points (nose, neck, mid_hip) belong to no part
    if (!any_side && !starts(n, side)) continue;
    const bool hand = std::find(kHandParts.begin(), kHandParts.end(), rest) != kHandParts.end();
    const bool foot = ends(rest, "toe") || rest == "heel";
    const bool face = rest == "eye" || rest == "ear" || starts(rest, "eye_") || starts(rest, "mouth");
    const bool take = ends(part, "hand") || part == "hands" ? hand : ends(part, "foot") || part == "feet" ? foot : !face;
    if (take) out.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace skelformer
