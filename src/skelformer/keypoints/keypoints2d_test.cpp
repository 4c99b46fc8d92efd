#include "skelformer/keypoints/keypoints2d.h"

#include <gtest/gtest.h>

#include <cmath>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

MultiViewKeypoints2D two_views(float dx) {
  MultiViewKeypoints2D kp;
  kp.layout = "coco17";
  kp.camera_names = {"a", "b"};
  kp.resize(2, 4, 1, 17);
  for (int64_t c = 0; c < 2; ++c)
    for (int64_t f = 0; f < 4; ++f)
      for (int64_t k = 0; k < 17; ++k) {
        float* v = kp.at(c, f, 0, k);
        v[0] = 10.0f * k + dx * f, v[1] = 5.0f, v[2] = 0.9f;
      }
  return kp;
}

// Distances per keypoint over cameras x frames: frame f is shifted by 3f px, so the 8 pairs are 0, 0, 3, 3, 6,
// 6, 9, 9 px (median = element 4 = 6, p95 = element 7 = 9). Low scores and missing keypoints do not count.
TEST(KeypointAgreement, MedianAndP95PerKeypoint) {
  auto a = two_views(0), b = two_views(3);
  b.at(0, 0, 0, 5)[2] = 0.1f;  // below min_score: one pair fewer for keypoint 5
  for (int64_t c = 0; c < 2; ++c)
    for (int64_t f = 0; f < 4; ++f) b.at(c, f, 0, 7)[2] = 0;  // keypoint 7 missing everywhere
  auto r = keypoint_agreement(a, b, 0.3);
  ASSERT_EQ(r.size(), 16u);
  EXPECT_EQ(r[0].keypoint, 0);
  EXPECT_EQ(r[0].pairs, 8);
  EXPECT_DOUBLE_EQ(r[0].median_px, 6.0);
  EXPECT_DOUBLE_EQ(r[0].p95_px, 9.0);
  EXPECT_EQ(r[5].pairs, 7);
  EXPECT_EQ(r[7].keypoint, 8);  // 7 is left out
  auto other = two_views(0);
  other.layout = "body25b";
  EXPECT_THROW(keypoint_agreement(a, other, 0.3), Error);
  other = two_views(0);
  other.camera_names = {"a"};
  EXPECT_THROW(keypoint_agreement(a, other, 0.3), Error);
}


// MemoryKeypoints2DBlocks, counting its reads and whether it was finished.
class CountingBlocks : public MemoryKeypoints2DBlocks {
 public:
  using MemoryKeypoints2DBlocks::MemoryKeypoints2DBlocks;
  void read(int64_t first, int64_t count, MultiViewKeypoints2D& block) override {
    MemoryKeypoints2DBlocks::read(first, count, block);
    ++reads;
  }
  void finish() override { finished = true; }
  int reads = 0;
  bool finished = false;
};

TEST(Keypoints2DBlocks, CopyFramesAndReadAllBlocksGiveEveryFrameBack) {
  MultiViewKeypoints2D kp;
  kp.resize(3, 11, 2, 4);
  kp.layout = "coco17";
  kp.camera_names = {"a", "b", "c"};
  for (size_t i = 0; i < kp.data.size(); ++i) kp.data[i] = float(i);
  for (size_t i = 0; i < kp.person_ids.size(); ++i) kp.person_ids[i] = int32_t(i % 7);
  CountingBlocks blocks(kp);
  const MultiViewKeypoints2D all = read_all_blocks(blocks, 4);
  EXPECT_EQ(blocks.reads, 3);
  EXPECT_TRUE(blocks.finished);
  EXPECT_EQ(all.data, kp.data);
  EXPECT_EQ(all.person_ids, kp.person_ids);
  EXPECT_EQ(all.camera_names, kp.camera_names);
  // Frames 2..4 of camera 1, person 1, keypoint 3 land at frames 5..7.
  MultiViewKeypoints2D to;
  to.resize(3, 8, 2, 4);
  copy_frames(kp, 2, to, 5, 3);
  EXPECT_EQ(to.at(1, 6, 1, 3)[2], kp.at(1, 3, 1, 3)[2]);
  EXPECT_EQ(to.person_id(2, 7, 0), kp.person_id(2, 4, 0));
  EXPECT_TRUE(std::isnan(to.at(0, 4, 0, 0)[0]));  // untouched frames stay missing
  EXPECT_THROW(copy_frames(kp, 9, to, 0, 3), Error);   // past the source's end
  EXPECT_THROW(copy_frames(kp, 0, to, 6, 3), Error);   // past the target's end
  MultiViewKeypoints2D other;
  other.resize(2, 11, 2, 4);
  EXPECT_THROW(copy_frames(kp, 0, other, 0, 1), Error);  // other cameras
  EXPECT_THROW(read_all_blocks(blocks, 0), Error);
}

}  // namespace
}  // namespace skelformer
