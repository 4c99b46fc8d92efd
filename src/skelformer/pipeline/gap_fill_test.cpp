#include "skelformer/pipeline/gap_fill.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/geometry/rotation.h"

namespace skelformer {
namespace {

using I = FrameIssue;

std::vector<FrameIssue> pattern(int64_t F, const std::vector<std::tuple<int64_t, int64_t, FrameIssue>>& runs) {
  std::vector<FrameIssue> v(static_cast<size_t>(F), I::kNone);
  for (const auto& [b, e, issue] : runs)
    for (int64_t t = b; t < e; ++t) v[t] = issue;
  return v;
}

TEST(FindGaps, ShortInnerGapsAreFilledLongAndEndGapsHeld) {
  // 10 fps: 0.5 s = 5 frames.
  auto issues = pattern(60, {{0, 2, I::kNoPerson}, {10, 15, I::kFewKeypoints}, {20, 26, I::kNoPerson},
                             {40, 41, I::kPoorFit}, {57, 60, I::kNoPerson}});
  issues[12] = I::kNoPerson;
  const auto gaps = find_gaps(issues, 10.0, GapPolicy{});
  ASSERT_EQ(gaps.size(), 5u);
  EXPECT_EQ(gaps[0].begin, 0);
  EXPECT_EQ(gaps[0].end, 2);
  EXPECT_FALSE(gaps[0].filled);  // at the start: hold the first valid frame
  EXPECT_EQ(gaps[0].hold_frame, 2);
  EXPECT_TRUE(gaps[1].filled);   // 5 frames = 0.5 s: filled
  ASSERT_EQ(gaps[1].issues.size(), 2u);
  EXPECT_EQ(gaps[1].issues[0], std::make_pair(I::kFewKeypoints, int64_t{4}));
  EXPECT_EQ(gaps[1].issues[1], std::make_pair(I::kNoPerson, int64_t{1}));
  EXPECT_FALSE(gaps[2].filled);  // 6 frames = 0.6 s: held at the last valid frame
  EXPECT_EQ(gaps[2].hold_frame, 19);
  EXPECT_TRUE(gaps[3].filled);
  EXPECT_FALSE(gaps[4].filled);  // at the end
  EXPECT_EQ(gaps[4].hold_frame, 56);
  EXPECT_EQ(gaps[1].describe(10.0), "frames 10-14 (5, 0.50 s): filled; too few keypoints 4, no person 1");
  EXPECT_EQ(gaps[2].describe(10.0), "frames 20-25 (6, 0.60 s): held (frame 19); no person 6");
  EXPECT_TRUE(find_gaps(pattern(10, {}), 30.0, GapPolicy{}).empty());
  GapPolicy never;
  never.max_fill_seconds = 0;
  EXPECT_FALSE(find_gaps(pattern(10, {{3, 4, I::kNoPerson}}), 30.0, never)[0].filled);
  EXPECT_THROW(find_gaps(issues, 0.0, GapPolicy{}), Error);
}

at::Tensor about_z(double angle) { return torch::tensor({0.0, 0.0, angle}, torch::kDouble); }

TEST(FillGaps, SlerpsRotationsAndInterpolatesTranslation) {
  const int64_t F = 8, J = 2;
  at::Tensor poses = torch::zeros({F, 3 * J}, torch::kDouble);
  at::Tensor trans = torch::zeros({F, 3}, torch::kDouble);
  for (int64_t t = 0; t < F; ++t) {
    poses[t].slice(0, 0, 3) = about_z(0.1 * t);
    poses[t].slice(0, 3, 6) = torch::tensor({0.3, 0.0, 0.0}, torch::kDouble);
    trans[t] = torch::tensor({1.0 * t, 2.0, 0.0}, torch::kDouble);
  }
  // Frames 2-4 invalid (garbage), filled from frames 1 and 5; frame 7 invalid at the end, held from 6.
  const at::Tensor original = poses.clone();
  poses.slice(0, 2, 5).fill_(2.5);
  trans.slice(0, 2, 5).fill_(-9);
  poses[7].fill_(1.0);
  const auto issues = pattern(F, {{2, 5, I::kNoPerson}, {7, 8, I::kNoPerson}});
  const auto gaps = find_gaps(issues, 30.0, GapPolicy{});
  ASSERT_EQ(gaps.size(), 2u);
  fill_gaps(poses, trans, gaps);
  for (int64_t t = 2; t < 5; ++t) {
    EXPECT_NEAR(poses[t][2].item<double>(), 0.1 * t, 1e-9) << t;  // slerp about one axis is linear in the angle
    EXPECT_NEAR(poses[t][3].item<double>(), 0.3, 1e-9) << t;
    EXPECT_NEAR(trans[t][0].item<double>(), 1.0 * t, 1e-12) << t;
    EXPECT_NEAR(trans[t][1].item<double>(), 2.0, 1e-12) << t;
  }
  EXPECT_TRUE(torch::equal(poses[7], original[6]));
  EXPECT_TRUE(torch::equal(trans[7], trans[6]));
  EXPECT_TRUE(torch::equal(poses.slice(0, 0, 2), original.slice(0, 0, 2)));  // valid frames untouched
  EXPECT_TRUE(torch::equal(poses.slice(0, 5, 7), original.slice(0, 5, 7)));
}

TEST(FillGaps, SlerpTakesTheShorterArcAcrossPi) {
  // Frames at +170 and -170 degrees about z are 20 degrees apart the short way, through 180.
  const int64_t F = 3;
  const double a = 170.0 * 3.14159265358979323846 / 180;
  at::Tensor poses = torch::zeros({F, 3}, torch::kDouble);
  at::Tensor trans = torch::zeros({F, 3}, torch::kDouble);
  poses[0] = about_z(a);
  poses[2] = about_z(-a);
  fill_gaps(poses, trans, find_gaps(pattern(F, {{1, 2, I::kPoorFit}}), 30.0, GapPolicy{}));
  const at::Tensor R = axis_angle_to_matrix(poses.reshape({F, 3}));
  const at::Tensor half_turn = axis_angle_to_matrix(about_z(3.14159265358979323846));
  EXPECT_LT(geodesic_distance(R[1], half_turn).item<double>(), 1e-9);
  double q0[4] = {1, 0, 0, 0}, q1[4] = {-1, 0, 0, 0}, out[4];
  slerp(q0, q1, 0.5, out);  // the same rotation
  EXPECT_NEAR(std::abs(out[0]), 1.0, 1e-12);
}

TEST(FillGaps, NoValidFrameIsAnError) {
  at::Tensor poses = torch::zeros({4, 3}, torch::kDouble), trans = torch::zeros({4, 3}, torch::kDouble);
  const auto gaps = find_gaps(pattern(4, {{0, 4, I::kNoPerson}}), 30.0, GapPolicy{});
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_THROW(fill_gaps(poses, trans, gaps), Error);
}

}  // namespace
}  // namespace skelformer
