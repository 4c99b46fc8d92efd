#include "skelformer/io/export_frame.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/body/body.h"
#include "skelformer/body/family_skeleton.h"
#include "skelformer/core/check.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/bvh_io.h"
#include "skelformer/io/export_test_motion.h"
#include "skelformer/io/motion_bvh.h"

namespace skelformer {
namespace {

// The default body (cached per machine): the up estimate needs a body shaped like a person.
const BodyModel& default_body() {
  static const BodyModel m = load_body_model("default");
  return m;
}

at::Tensor vec(double x, double y, double z) { return torch::tensor({x, y, z}, torch::kDouble); }

at::Tensor fk_joints(const BodyModel& body, const MotionSequence& m) {
  ForwardOptions fo;
  fo.vertices = false;
  return forward_axis_angle(body, m.poses, m.betas, m.trans, fo).joints.to(torch::kDouble);
}

TEST(ExportFrame, AxisRotationsAreTheDocumentedMaps) {
  const auto p = vec(1, 2, 3);
  const std::vector<std::pair<std::string, at::Tensor>> expected = {
      {"+y", vec(1, 2, 3)}, {"+z", vec(1, 3, -2)}, {"+x", vec(-2, 1, 3)},
      {"-y", vec(1, -2, -3)}, {"-z", vec(1, -3, 2)}, {"-x", vec(2, -1, 3)}};
  for (const auto& [axis, want] : expected) {
    auto E = up_to_y_rotation(parse_up_axis(axis, "test"));
    EXPECT_TRUE(torch::allclose(torch::matmul(E, p), want, 1e-12, 1e-12)) << axis << ": " << torch::matmul(E, p);
    EXPECT_NEAR(torch::det(E).item<double>(), 1.0, 1e-12) << axis;
  }
  EXPECT_TRUE(torch::allclose(up_to_y_rotation(parse_up_axis("z", "test")), up_to_y_rotation({0, 0, 1})));
  EXPECT_THROW(parse_up_axis("up", "test"), Error);
  EXPECT_THROW(up_to_y_rotation({0, 0, 0}), Error);
}

TEST(ExportFrame, TiltedUpGoesToYWithoutATurnAboutTheVertical) {
  const std::array<double, 3> u{0.3, 0.2, 0.9};
  auto E = up_to_y_rotation(u);
  auto ut = vec(u[0], u[1], u[2]);
  ut = ut / ut.norm();
  EXPECT_TRUE(torch::allclose(torch::matmul(E, ut), vec(0, 1, 0), 1e-12, 1e-12));
  // The shortest arc turns about u x Y only: that direction is unchanged (no heading change).
  auto k = torch::cross(ut, vec(0, 1, 0), 0);
  EXPECT_TRUE(torch::allclose(torch::matmul(E, k), k, 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(torch::matmul(E, E.transpose(0, 1)), torch::eye(3, torch::kDouble), 1e-12, 1e-12));
}

TEST(ExportFrame, AutoFindsZUpAndPutsTheFeetOnTheFloor) {
  const auto& body = default_body();
  auto m = export_testing::z_up_motion();
  ExportFrameOptions o;
  auto f = export_frame_for_motion(m, body, o);
  EXPECT_EQ(f.up_source, "auto, snapped to +z") << f.describe();
  EXPECT_TRUE(torch::allclose(f.rotation, up_to_y_rotation({0, 0, 1}), 1e-12, 1e-12));
  EXPECT_TRUE(f.floor);
  auto out = to_export_frame(m, body, f);
  auto before = fk_joints(body, m), after = fk_joints(body, out);
  // Every joint moves as a point, E x + o; local rotations are unchanged.
  EXPECT_LT((after - apply_export_frame(f, before)).abs().max().item<double>(), 1e-9);
  EXPECT_TRUE(torch::allclose(out.poses.slice(1, 3), m.poses.slice(1, 3)));
  // The lowest foot joint over the sequence is at y = 0.
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  double lowest = 1e9;
  for (const char* n : {"left_ankle", "right_ankle", "left_foot", "right_foot"}) {
    const int64_t j = std::find(names.begin(), names.end(), n) - names.begin();
    lowest = std::min(lowest, after.select(1, j).select(1, 1).min().item<double>());
  }
  EXPECT_NEAR(lowest, 0.0, 1e-9);
  // Given axes and no floor: the rotation only.
  o.up = "+z";
  o.floor = false;
  auto g = export_frame_for_motion(m, body, o);
  EXPECT_EQ(g.up_source, "given");
  EXPECT_EQ(g.offset[1], 0.0);
  EXPECT_NE(g.describe().find("no floor shift"), std::string::npos) << g.describe();
}

TEST(ExportFrame, SmallTiltsSnapLargeOnesAreKept) {
  const auto& body = default_body();
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  auto small = export_frame_for_motion(export_testing::z_up_motion(12, 30.0, 0.05), body, {});
  EXPECT_EQ(small.up_source, "auto, snapped to +z") << small.describe();
  auto tilted = export_testing::z_up_motion(12, 30.0, 0.5);
  auto big = export_frame_for_motion(tilted, body, {});
  EXPECT_EQ(big.up_source, "auto, not snapped: nearest axis +z") << big.describe();
  // Not snapped: the estimate itself becomes +Y.
  auto j = fk_joints(body, tilted);
  auto d = j.select(1, 12) - j.select(1, 0);
  auto mean = (d / d.norm(2, -1, true)).mean(0);
  mean = mean / mean.norm();
  EXPECT_TRUE(torch::allclose(torch::matmul(big.rotation, mean), vec(0, 1, 0), 1e-9, 1e-9));
  EXPECT_EQ(names[12], "neck");
  // Bad joints are an error.
  auto bad = j.clone();
  bad[0][0][0] = NAN;
  EXPECT_THROW(export_frame_from_joints(bad, names, {}), Error);
}

// The BVH written from the motion in the export frame, read back by bvh_forward, is the FK joints after the same
// change of axes.
TEST(ExportFrame, BvhInTheExportFrameReproducesTheRotatedJoints) {
  const auto& body = default_body();
  auto m = export_testing::z_up_motion(8);
  auto f = export_frame_for_motion(m, body, {});
  auto bvh = parse_bvh(format_bvh(motion_to_bvh(to_export_frame(m, body, f), body, BvhExportOptions{})), "bvh");
  auto pose = bvh_forward(bvh);
  auto want = apply_export_frame(f, fk_joints(body, m));
  const auto& names = family_joint_names(BodyFamily::kSMPLH);
  for (int64_t j = 0; j < 52; ++j) {
    auto err = (pose.positions.select(1, bvh.index(names[j])) / 100.0 - want.select(1, j)).norm(2, -1).max();
    EXPECT_LT(err.item<double>(), 1e-3) << names[j];
  }
}

}  // namespace
}  // namespace skelformer
