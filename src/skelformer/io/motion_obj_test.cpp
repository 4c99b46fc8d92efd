#include "skelformer/io/motion_obj.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "skelformer/body/body.h"
#include "skelformer/core/check.h"
#include "skelformer/io/body_model_io.h"
#include "skelformer/io/export_test_motion.h"

namespace skelformer {
namespace {

namespace fs = std::filesystem;

TEST(MotionObj, OneMeshPerFrameAsBodyPoseWritesIt) {
  const auto body = load_body_model("default");
  auto m = export_testing::z_up_motion(3);
  const auto dir = (fs::temp_directory_path() / ("skelformer_obj_test_" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  ObjSequenceOptions o;
  o.batch = 2;  // two batches
  auto paths = write_obj_sequence(dir, m, body, o);
  ASSERT_EQ(paths.size(), 3u);
  EXPECT_EQ(fs::path(paths[2]).filename().string(), "frame_000002.obj");
  EXPECT_EQ(obj_frame_name(o, 12, 1234567), "frame_0000012.obj");
  auto want = forward_axis_angle(body, m.poses, m.betas, m.trans).vertices.to(torch::kDouble);
  for (int64_t f = 0; f < 3; ++f) {
    std::ifstream in(paths[f]);
    std::string line;
    std::vector<double> v;
    int64_t faces = 0;
    while (std::getline(in, line)) {
      std::istringstream s(line);
      std::string tag;
      s >> tag;
      double x, y, z;
      if (tag == "v" && (s >> x >> y >> z)) v.insert(v.end(), {x, y, z});
      if (tag == "f") ++faces;
    }
    ASSERT_EQ(int64_t(v.size()), 3 * body.num_vertices()) << paths[f];
    EXPECT_EQ(faces, body.num_faces());
    auto got = torch::tensor(v, torch::kDouble).view({-1, 3});
    EXPECT_LT((got - want[f]).abs().max().item<double>(), 1e-6) << paths[f];
  }
  MotionSequence empty;
  EXPECT_THROW(write_obj_sequence(dir, empty, body), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skelformer
