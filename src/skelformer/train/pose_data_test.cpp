// Tests of the training data loader: sources and their weights, held-out patterns, the quality checks.
#include "skelformer/train/pose_data.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"
#include "skelformer/fit/fit_test_support.h"

namespace skelformer {
namespace {
namespace fs = std::filesystem;

// An AMASS split-layout file of F frames at 30 fps: a slow smooth motion, optionally with a body joint flipped
// by 180 degrees at frame `flip`, and a stated fit_loss (< 0: none).
void write_clip(const fs::path& path, int64_t F, int64_t flip, double fit_loss) {
  auto t = torch::arange(F, torch::kDouble).view({F, 1}) / 30.0;
  auto body = (torch::sin(t * 2.0) * 0.3).expand({F, 63}).clone();
  if (flip >= 0) body[flip].slice(0, 3 * 4, 3 * 5).copy_(torch::tensor({M_PI, 0.0, 0.0}, torch::kDouble));  // knee
  Npz npz;
  npz["root_orient"] = tensor_to_npy(torch::zeros({F, 3}, torch::kDouble));
  npz["pose_body"] = tensor_to_npy(body);
  npz["trans"] = tensor_to_npy(torch::cat({t, torch::zeros({F, 2}, torch::kDouble)}, 1));  // 1 m/s
  npz["mocap_framerate"] = NpyArray::scalar_double(30.0);
  if (fit_loss >= 0) npz["fit_loss"] = NpyArray::scalar_double(fit_loss);
  write_npz(path.string(), npz);
}

TEST(PoseData, HeldOutPatternsMatchWholeNames) {
  EXPECT_TRUE(clip_matches("gBR_sBM_cAll_d03_mBR0_ch01", {"*_d03_*"}));
  EXPECT_FALSE(clip_matches("gBR_sBM_cAll_d13_mBR0_ch01", {"*_d03_*"}));
  EXPECT_TRUE(clip_matches("01_14", default_validation_clips()));
  EXPECT_FALSE(clip_matches("01_1", {"01_14"}));  // names without a wildcard match exactly
}

TEST(PoseData, QualityChecksDropFastFramesAndFailedFitsPerSource) {
  const auto root = fs::temp_directory_path() / "sf_pose_data_test";
  fs::remove_all(root);
  fs::create_directories(root / "dance");
  fs::create_directories(root / "mocap");
  write_clip(root / "dance" / "gBR_sBM_cAll_d01_mBR0_ch01.npz", 40, 10, 1.5);  // a flip: frames 9-11 go
  write_clip(root / "dance" / "gBR_sBM_cAll_d02_mBR0_ch02.npz", 40, -1, 50.0);  // a failed fit: the whole clip
  write_clip(root / "dance" / "gBR_sBM_cAll_d03_mBR0_ch03.npz", 30, -1, 1.0);   // a held-out dancer
  write_clip(root / "dance" / "gBR_sBM_cAll_d04_mBR0_ch04.npz", 40, 20, -1);    // no stated loss: checked anyway
  write_clip(root / "mocap" / "01_01.npz", 20, -1, -1);
  PoseDataOptions o;
  o.source_weights = {1.0, 3.0};
  auto d = load_pose_data({(root / "dance").string(), (root / "mocap").string()}, fit_test::body(), o);
  ASSERT_EQ(d.sources.size(), 2u);
  const auto& dance = d.sources[0];
  EXPECT_EQ(dance.name, "dance");
  ASSERT_EQ(dance.dropped_clips.size(), 1u);
  EXPECT_NE(dance.dropped_clips[0].find("d02"), std::string::npos);
  EXPECT_NE(dance.dropped_clips[0].find("fit_loss"), std::string::npos);
  EXPECT_EQ(dance.dropped_frames, 6);  // three around each flip
  EXPECT_EQ(dance.held_out_clips, 1);
  EXPECT_EQ(dance.end - dance.begin, 2 * (37 + 37));  // mirrored copies included
  EXPECT_EQ(d.sources[1].begin, dance.end);
  EXPECT_EQ(d.sources[1].end - d.sources[1].begin, 2 * 20);
  EXPECT_DOUBLE_EQ(dance.weight, 0.25);
  EXPECT_DOUBLE_EQ(d.sources[1].weight, 0.75);
  ASSERT_EQ(d.validation.size(), 1u);
  EXPECT_EQ(d.validation[0].source, 0);
  EXPECT_DOUBLE_EQ(d.validation[0].fit_loss, 1.0);
  // A clip made mostly of bad frames goes whole; a weight per path is required.
  o.max_joint_speed = 0.1;  // the smooth motion itself is faster than that
  EXPECT_THROW(load_pose_data({(root / "dance").string()}, fit_test::body(), o), Error);  // 2 weights, 1 path
  o.source_weights.clear();
  EXPECT_THROW(load_pose_data({(root / "dance").string()}, fit_test::body(), o), Error);  // nothing left to train on
  fs::remove_all(root);
}

TEST(PoseData, GoodFramesFlagBothSidesOfAJump) {
  PoseClip c;
  c.fps = 30;
  c.rotations = torch::eye(3).expand({10, 52, 3, 3}).clone();
  c.trans = torch::zeros({10, 3});
  c.trans[5][0] = 1.0;  // a 1 m jump in one frame: 30 m/s
  auto g = good_frames(c, PoseDataOptions{});
  auto expect = torch::ones({10}, torch::kBool);
  expect[4] = expect[5] = expect[6] = false;
  EXPECT_TRUE(torch::equal(g, expect));
}

}  // namespace
}  // namespace skelformer
