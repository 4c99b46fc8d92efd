#include "skelformer/keypoints/layout.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

TEST(Layout, SizesOfEveryLayout) {
  const std::map<std::string, int> sizes = {{"coco17", 17},    {"h36m17", 17},      {"coco_wholebody133", 133},
                                            {"wholebody65", 65}, {"halpe26", 26},     {"body25", 25},
                                            {"body25b", 25},    {"blazepose33", 33}, {"hand21", 21}};
  EXPECT_EQ(layout_names().size(), sizes.size());
  for (const auto& [name, k] : sizes) {
    const auto& l = get_layout(name);
    EXPECT_EQ(l.size(), k) << name;
    EXPECT_EQ(l.name, name);
  }
}

TEST(Layout, UnknownLayoutListsKnownOnes) {
  try {
    get_layout("body26");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("body26"), std::string::npos);
    EXPECT_NE(msg.find("wholebody65"), std::string::npos);
  }
}

TEST(Layout, FixedOrders) {
  const auto& c = get_layout("coco17");
  EXPECT_EQ(c.names[0], "nose");
  EXPECT_EQ(c.names[5], "left_shoulder");
  EXPECT_EQ(c.names[16], "right_ankle");
  const auto& w = get_layout("wholebody65");
  EXPECT_EQ(w.names[17], "left_big_toe");
  EXPECT_EQ(w.names[22], "right_heel");
  EXPECT_EQ(w.names[23], "left_hand_root");
  EXPECT_EQ(w.names[24], "left_thumb1");
  EXPECT_EQ(w.names[43], "left_pinky4");
  EXPECT_EQ(w.names[44], "right_hand_root");
  EXPECT_EQ(w.names[64], "right_pinky4");
  const auto& cw = get_layout("coco_wholebody133");
  EXPECT_EQ(cw.names[23], "face_0");
  EXPECT_EQ(cw.names[91], "left_hand_root");
  EXPECT_EQ(cw.names[112], "right_hand_root");
  const auto& b = get_layout("body25b");  // OpenPose experimental BODY_25B
  EXPECT_EQ(b.index("neck"), 17);
  EXPECT_EQ(b.index("head_top"), 18);
  EXPECT_EQ(b.index("left_big_toe"), 19);
  EXPECT_EQ(b.index("right_heel"), 24);
  EXPECT_EQ(b.index("right_shoulder"), 6);
  const auto& o = get_layout("body25");
  EXPECT_EQ(o.index("neck"), 1);
  EXPECT_EQ(o.index("mid_hip"), 8);
  EXPECT_EQ(o.index("left_ear"), 18);
  const auto& h = get_layout("h36m17");
  EXPECT_EQ(h.names[0], "pelvis");
  EXPECT_EQ(h.names[10], "head_top");
  EXPECT_EQ(h.names[16], "right_wrist");
  const auto& hp = get_layout("halpe26");
  EXPECT_EQ(hp.index("head_top"), 17);
  EXPECT_EQ(hp.index("mid_hip"), 19);
  EXPECT_EQ(hp.index("right_heel"), 25);
  EXPECT_EQ(get_layout("blazepose33").index("left_hip"), 23);
}

TEST(Layout, FlipPermutationIsAnInvolutionAndSwapsSides) {
  for (const auto& name : layout_names()) {
    const auto& l = get_layout(name);
    auto p = l.flip_permutation();
    ASSERT_EQ(static_cast<int>(p.size()), l.size());
    for (int i = 0; i < l.size(); ++i) {
      EXPECT_EQ(p[p[i]], i) << name << " " << l.names[i];
      const std::string& n = l.names[i];
      if (n.rfind("left_", 0) == 0) EXPECT_EQ(l.names[p[i]], "right_" + n.substr(5)) << name;
    }
  }
  const auto& cw = get_layout("coco_wholebody133");
  auto p = cw.flip_permutation();
  EXPECT_EQ(cw.names[p[cw.index("face_0")]], "face_16");
  EXPECT_EQ(cw.names[p[cw.index("face_36")]], "face_45");
  EXPECT_EQ(p[cw.index("face_30")], cw.index("face_30"));  // nose tip on the mid-line
}

TEST(Layout, EdgesAreValidAndDistinct) {
  for (const auto& name : layout_names()) {
    const auto& l = get_layout(name);
    EXPECT_FALSE(l.edges.empty()) << name;
    std::set<std::pair<int, int>> seen;
    for (auto [a, b] : l.edges) {
      EXPECT_TRUE(a >= 0 && a < l.size() && b >= 0 && b < l.size() && a != b) << name;
      EXPECT_TRUE(seen.insert({std::min(a, b), std::max(a, b)}).second) << name << " repeats an edge";
    }
  }
}

TEST(Layout, MappingByNameMarksAbsentKeypoints) {
  const auto& b = get_layout("body25b");
  const auto& w = get_layout("wholebody65");
  auto m = layout_mapping(b, w);
  ASSERT_EQ(m.size(), 65u);
  for (int i = 0; i < 17; ++i) EXPECT_EQ(m[i], i);  // body25b starts with the coco17 body
  EXPECT_EQ(m[w.index("left_big_toe")], 19);
  EXPECT_EQ(m[w.index("right_heel")], 24);
  for (int i = 23; i < 65; ++i) EXPECT_EQ(m[i], -1) << w.names[i];  // no hands in body25b
  auto back = layout_mapping(w, b);
  EXPECT_EQ(back[b.index("neck")], -1);
  EXPECT_EQ(back[b.index("head_top")], -1);
  // Identity mapping.
  auto id = layout_mapping(w, w);
  for (int i = 0; i < 65; ++i) EXPECT_EQ(id[i], i);
  // wholebody65 is coco_wholebody133 without the face.
  auto f = layout_mapping(get_layout("coco_wholebody133"), w);
  for (int i = 0; i < 23; ++i) EXPECT_EQ(f[i], i);
  for (int i = 23; i < 65; ++i) EXPECT_EQ(f[i], i + 68);
}

TEST(Layout, SidedHandMapsOntoWholebody) {
  auto lh = sided_hand_layout("left");
  EXPECT_EQ(lh.name, "left_hand21");
  auto m = layout_mapping(lh, get_layout("wholebody65"));
  for (int i = 0; i < 21; ++i) EXPECT_EQ(m[23 + i], i);
  EXPECT_EQ(m[44], -1);
  EXPECT_THROW(sided_hand_layout("middle"), Error);
}

TEST(Layout, MakeLayoutRejectsBadDefinitions) {
  EXPECT_THROW(make_layout("x", {"a", "a"}, {}), Error);
  EXPECT_THROW(make_layout("x", {"a", "b"}, {{"a", "c"}}), Error);
  auto l = make_layout("x", {"left_a", "right_a", "c"}, {{"left_a", "c"}});
  ASSERT_EQ(l.flip_pairs.size(), 1u);
  EXPECT_EQ(l.flip_pairs[0], std::make_pair(0, 1));
}

TEST(Layout, BodyPartsByName) {
  const auto& wb = get_layout("wholebody65");
  auto names_of = [&](const std::string& part) {
    std::set<std::string> out;
    for (int i : body_part_keypoints(wb.names, part)) out.insert(wb.names[i]);
    return out;
  };
  EXPECT_EQ(body_part_keypoints(wb.names, "hands").size(), 42u);
  EXPECT_EQ(body_part_keypoints(wb.names, "left_hand").size(), 21u);
  EXPECT_TRUE(names_of("left_hand").count("left_hand_root"));
  EXPECT_FALSE(names_of("left_hand").count("left_wrist"));  // the body's wrist stays
  EXPECT_EQ(names_of("feet"), (std::set<std::string>{"left_big_toe", "left_small_toe", "left_heel", "right_big_toe",
                                                     "right_small_toe", "right_heel"}));
  EXPECT_EQ(names_of("right_foot").size(), 3u);
  // A side: its arm, leg, foot and hand, not its eye or ear, nothing of the other side or the mid-line.
  auto left = names_of("left_side");
  EXPECT_EQ(left.size(), 6u + 3u + 21u);
  for (const char* n : {"left_shoulder", "left_wrist", "left_hip", "left_ankle", "left_heel", "left_pinky4"})
    EXPECT_TRUE(left.count(n)) << n;
  for (const char* n : {"left_eye", "left_ear", "nose", "right_hip"}) EXPECT_FALSE(left.count(n)) << n;
  // BODY_25 has no hand points; its neck and mid-hip are on no side.
  const auto& b25 = get_layout("body25");
  EXPECT_TRUE(body_part_keypoints(b25.names, "hands").empty());
  EXPECT_EQ(body_part_keypoints(b25.names, "right_side").size(), 9u);
  EXPECT_THROW(body_part_keypoints(wb.names, "tail"), Error);
}

}  // namespace
}  // namespace skelformer
