#include "skelformer/io/motion_keypoints.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/export_test_motion.h"
#include "skelformer/io/trc_io.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {
namespace {

TEST(MotionKeypoints, AreTheBodysRegressedKeypointsAndRoundTripThroughTrc) {
  const auto body = load_body_model("default");
  auto m = export_testing::z_up_motion(5, 60.0);
  auto k = motion_keypoints(m, body, "wholebody65");
  ASSERT_EQ(k.frames, 5);
  ASSERT_EQ(k.num_keypoints, 65);
  EXPECT_DOUBLE_EQ(k.fps, 60.0);
  k.validate("test");
  auto want = regress_keypoints(body, "wholebody65", forward_axis_angle(body, m.poses, m.betas, m.trans).vertices);
  auto got = torch::tensor(k.keypoints).view({5, 65, 3});
  EXPECT_LT((got - want.to(torch::kFloat)).abs().max().item<double>(), 1e-5);
  // As `export --format trc` writes it: Pose2Sim names, the Z-up world mapped to OpenSim's Y-up.
  const auto path = (std::filesystem::temp_directory_path() /
                     ("skelformer_motion_kp_" + std::to_string(::getpid()) + ".trc")).string();
  TrcWriteOptions o;
  o.pose2sim_names = true;
  write_trc(path, k, get_layout("wholebody65").names, o);
  auto t = read_trc(path);
  ASSERT_EQ(t.frames, 5);
  ASSERT_EQ(t.markers.size(), 65u);
  EXPECT_EQ(t.markers[get_layout("wholebody65").index("right_hip")], "RHip");
  double worst = 0;
  for (int64_t f = 0; f < 5; ++f)
    for (int64_t j = 0; j < 65; ++j) {
      double w[3];
      trc_to_world(TrcAxes::kZUp, &t.xyz[(f * 65 + j) * 3], w);
      for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(w[a] - got[f][j][a].item<double>()));
    }
  EXPECT_LT(worst, 1e-4);
  std::filesystem::remove(path);
  EXPECT_THROW(motion_keypoints(m, body, "no_such_layout"), Error);
}

}  // namespace
}  // namespace skelformer
