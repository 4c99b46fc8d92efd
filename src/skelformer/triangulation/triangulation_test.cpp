#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <cmath>
#include <cstring>
#include <random>

#include "skelformer/core/check.h"
#include "skelformer/keypoints/layout.h"
#include "skelformer/triangulation/dlt.h"
#include "skelformer/triangulation/person_selection.h"
#include "skelformer/triangulation/sequence.h"

namespace skelformer {
namespace {

// A ring of cameras at radius 3 m, height 1.5 m, looking at the origin (world z up).
std::vector<Camera> ring(int n, bool distortion = false) {
  std::vector<Camera> cams;
  for (int i = 0; i < n; ++i) {
    Camera c;
    c.name = "cam" + std::to_string(i + 1);
    c.width = 1000;
    c.height = 1000;
    c.K << 1000, 0, 500, 0, 1000, 500, 0, 0, 1;
    const double a = 2 * M_PI * i / n + 0.3;
    const Eigen::Vector3d C(3 * std::cos(a), 3 * std::sin(a), 1.5 + 0.2 * (i % 2));
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 1.0) - C).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    c.R.row(0) = x;
    c.R.row(1) = y;
    c.R.row(2) = z;
    c.t = -c.R * C;
    if (distortion) c.dist = {-0.15, 0.03, 0.001, -0.001, 0.0};
    cams.push_back(c);
  }
  return cams;
}

std::vector<float> observe(const std::vector<Camera>& cams, const Eigen::Vector3d& X, float score = 0.9f,
                           bool distort = false) {
  std::vector<float> o;
  for (const auto& c : cams) {
    const Eigen::Vector2d p = c.project(X, distort);
    o.insert(o.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), score});
  }
  return o;
}

TEST(Dlt, ExactRecoveryWithoutNoise) {
  const auto cams = ring(4);
  const PointTriangulator tri(cams, {});
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d X(u(rng), u(rng), 1.0 + u(rng));
    const auto o = observe(cams, X);
    const PointEstimate e = tri.triangulate(o.data());
    ASSERT_TRUE(e.valid);
    EXPECT_LT((e.X - X).norm(), 1e-5);  // float32 pixels: ~1e-4 px
    EXPECT_LT(e.error_px, 1e-3);
    EXPECT_EQ(e.views, 0xFu);
    EXPECT_NEAR(e.confidence, 0.9, 1e-6);
  }
}

TEST(Dlt, NormalEquationsMatchSvdOfTheWeightedSystem) {
  const auto cams = ring(5);
  TriangulationOptions opt;
  opt.selection = ViewSelection::kNone;
  opt.max_reprojection_px = 1e9;
  const PointTriangulator tri(cams, opt);
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, 3.0);
  std::uniform_real_distribution<double> score(0.3, 1.0);
  for (int i = 0; i < 50; ++i) {
    auto o = observe(cams, Eigen::Vector3d(0.1 * i / 50.0, -0.2, 1.1));
    Eigen::MatrixXd A(10, 4);
    for (int c = 0; c < 5; ++c) {
      o[3 * c] += static_cast<float>(noise(rng));
      o[3 * c + 1] += static_cast<float>(noise(rng));
      o[3 * c + 2] = static_cast<float>(score(rng));
      const Matrix34d P = cams[c].projection_matrix();
      A.row(2 * c) = o[3 * c + 2] * (P.row(0) - o[3 * c] * P.row(2));
      A.row(2 * c + 1) = o[3 * c + 2] * (P.row(1) - o[3 * c + 1] * P.row(2));
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    const Eigen::Vector4d v = svd.matrixV().col(3);
    const Eigen::Vector3d ref = v.head<3>() / v(3);
    const PointEstimate e = tri.triangulate(o.data());
    ASSERT_TRUE(e.valid);
    EXPECT_LT((e.X - ref).norm(), 1e-9);
  }
}

TEST(Dlt, ScoresWeightTheRows) {
  const auto cams = ring(3);
  TriangulationOptions opt;
  opt.selection = ViewSelection::kNone;
  opt.max_reprojection_px = 1e9;
  auto o = observe(cams, Eigen::Vector3d(0, 0, 1));
  o[0] += 20;  // camera 0 is off by 20 px
  o[2] = 0.35f;
  const PointEstimate low = PointTriangulator(cams, opt).triangulate(o.data());
  o[2] = 1.0f;
  const PointEstimate high = PointTriangulator(cams, opt).triangulate(o.data());
  opt.weight_by_score = false;
  const PointEstimate unit = PointTriangulator(cams, opt).triangulate(o.data());
  ASSERT_TRUE(low.valid && high.valid && unit.valid);
  EXPECT_LT((low.X - Eigen::Vector3d(0, 0, 1)).norm(), (high.X - Eigen::Vector3d(0, 0, 1)).norm());
  EXPECT_GT((high.X - unit.X).norm(), 1e-6);  // 1.0 vs 0.9 weights differ from unit weights
  o[2] = 0.9f;  // equal scores everywhere: the same point as unit weights (a common scale)
  opt.weight_by_score = true;
  const PointEstimate equal = PointTriangulator(cams, opt).triangulate(o.data());
  EXPECT_LT((equal.X - unit.X).norm(), 1e-9);
}

class Outliers : public ::testing::TestWithParam<ViewSelection> {};

TEST_P(Outliers, PlantedOutlierViewIsDropped) {
  const auto cams = ring(5);
  TriangulationOptions opt;
  opt.selection = GetParam();
  const PointTriangulator tri(cams, opt);
  const Eigen::Vector3d X(0.2, -0.1, 1.2);
  for (int bad = 0; bad < 5; ++bad) {
    auto o = observe(cams, X);
    o[3 * bad] += 80;
    o[3 * bad + 1] -= 60;
    const PointEstimate e = tri.triangulate(o.data());
    ASSERT_TRUE(e.valid);
    EXPECT_FALSE(e.views >> bad & 1) << "outlier view " << bad << " kept";
    EXPECT_EQ(__builtin_popcountll(e.views), 4);
    EXPECT_LT((e.X - X).norm(), 1e-4);
    EXPECT_LT(e.error_px, 0.01);
  }
  // Two outliers out of five.
  auto o = observe(cams, X);
  o[0] += 90;
  o[7] += 70;
  const PointEstimate e = tri.triangulate(o.data());
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.views, 0b11010u);
  EXPECT_LT((e.X - X).norm(), 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Selections, Outliers,
                         ::testing::Values(ViewSelection::kCombinations, ViewSelection::kGreedy, ViewSelection::kRansac));

TEST(Dlt, NoRejectionKeepsOrRejectsTheWholePoint) {
  const auto cams = ring(4);
  TriangulationOptions opt;
  opt.selection = ViewSelection::kNone;
  auto o = observe(cams, Eigen::Vector3d(0, 0.1, 1));
  o[0] += 200;
  EXPECT_FALSE(PointTriangulator(cams, opt).triangulate(o.data()).valid);
}

TEST(Dlt, MissingViewsAndThreshold) {
  const auto cams = ring(4);
  const PointTriangulator tri(cams, {});
  const Eigen::Vector3d X(0.1, 0.1, 0.9);
  auto o = observe(cams, X);
  o[2] = 0.29f;  // below the 0.3 threshold: occluded
  o[5] = 0.0f;
  o[6] = NAN;    // non-finite coordinates: missing
  PointEstimate e = tri.triangulate(o.data());
  EXPECT_FALSE(e.valid);  // only camera 3 left
  EXPECT_EQ(e.usable, 0b1000u);
  o = observe(cams, X);
  o[2] = 0.29f;
  e = tri.triangulate(o.data());
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.views, 0b1110u);
  EXPECT_LT((e.X - X).norm(), 1e-5);
  TriangulationOptions three;
  three.min_views = 3;
  o[5] = 0.1f;
  EXPECT_FALSE(PointTriangulator(cams, three).triangulate(o.data()).valid);
}

TEST(Dlt, Pose2SimLevelsStopAtMinViews) {
  // Two views that disagree by far more than the threshold: nothing to drop down to, so the point is missing.
  const auto cams = ring(2);
  auto o = observe(cams, Eigen::Vector3d(0, 0, 1));
  o[0] += 100;
  const PointEstimate e = PointTriangulator(cams, {}).triangulate(o.data());
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.usable, 0b11u);
}

TEST(Dlt, RejectsBadOptions) {
  const auto cams = ring(3);
  TriangulationOptions o;
  o.min_views = 1;
  EXPECT_THROW(PointTriangulator(cams, o), Error);
  o = {};
  o.max_reprojection_px = 0;
  EXPECT_THROW(PointTriangulator(cams, o), Error);
  EXPECT_THROW(parse_view_selection("best"), Error);
  EXPECT_EQ(parse_view_selection("ransac"), ViewSelection::kRansac);
}

// ---- sequences and person selection ------------------------------------------------------------------------

std::vector<Eigen::Vector3d> skeleton(const Eigen::Vector3d& root, double phase) {
  const auto& l = get_layout("coco17");
  std::vector<Eigen::Vector3d> j;
  for (int k = 0; k < l.size(); ++k)
    j.push_back(root + Eigen::Vector3d(0.15 * std::cos(k + phase), 0.15 * std::sin(1.7 * k), 0.1 * k));
  return j;
}

void put(MultiViewKeypoints2D& kp, const std::vector<Camera>& cams, int64_t f, int64_t slot, int c,
         const std::vector<Eigen::Vector3d>& joints, float score = 0.9f) {
  for (size_t k = 0; k < joints.size(); ++k) {
    const Eigen::Vector2d p = cams[c].project(joints[k]);
    float* d = kp.at(c, f, slot, static_cast<int64_t>(k));
    d[0] = static_cast<float>(p.x());
    d[1] = static_cast<float>(p.y());
    d[2] = score;
  }
}

TEST(Sequence, TwoPersonsShuffledSlotsAndADistractorAreSeparatedAndTracked) {
  const auto cams = ring(4);
  const int64_t F = 6, P = 3;
  MultiViewKeypoints2D kp;
  kp.resize(4, F, P, 17);
  kp.layout = "coco17";
  for (int c = 0; c < 4; ++c) kp.camera_names[c] = cams[c].name + "_json";
  std::vector<std::vector<std::vector<Eigen::Vector3d>>> truth(2, std::vector<std::vector<Eigen::Vector3d>>(F));
  for (int64_t f = 0; f < F; ++f) {
    truth[0][f] = skeleton(Eigen::Vector3d(-0.5 + 0.01 * f, 0, 0.2), 0.0);
    truth[1][f] = skeleton(Eigen::Vector3d(0.5, 0.02 * f, 0.2), 1.0);
    for (int c = 0; c < 4; ++c) {
      const bool swap = (c + f) % 2 == 1;  // slot order changes per view and frame
      put(kp, cams, f, swap ? 1 : 0, c, truth[0][f]);
      put(kp, cams, f, swap ? 0 : 1, c, truth[1][f]);
      if (c == 2) {  // a distractor seen by one camera only
        auto d = skeleton(Eigen::Vector3d(0, 0.6, 0.2), 2.0);
        put(kp, cams, f, 2, c, d);
      }
    }
  }
  PersonSelectionOptions sel;
  sel.max_persons = 2;
  const TriangulationResult r = triangulate_sequence(cams, kp, {}, sel);
  ASSERT_EQ(r.persons.size(), 2u);
  // Output person n follows one true person throughout.
  int who = -1;
  for (int n = 0; n < 2; ++n)
    for (int64_t f = 0; f < F; ++f)
      for (int k = 0; k < 17; ++k) {
        const float* x = &r.persons[n].keypoints[3 * (f * 17 + k)];
        ASSERT_GT(r.persons[n].confidence[f * 17 + k], 0.f);
        const Eigen::Vector3d X(x[0], x[1], x[2]);
        if (n == 0 && f == 0 && k == 0) who = (X - truth[0][0][0]).norm() < 1e-3 ? 0 : 1;
        const int t = n == 0 ? who : 1 - who;
        EXPECT_LT((X - truth[t][f][k]).norm(), 1e-4) << n << " " << f << " " << k;
      }
  EXPECT_EQ(r.summary.points, 2 * F * 17);
  EXPECT_EQ(r.summary.points_valid, 2 * F * 17);
  for (const auto& c : r.summary.cameras) {
    EXPECT_EQ(c.dropped, 0);
    EXPECT_LT(c.p95_error_px, 0.01);
  }
  // The distractor slot is never selected.
  for (const auto& s : r.selection)
    for (int64_t f = 0; f < F; ++f) EXPECT_NE(s[2 * F + f], 2);
}

TEST(Sequence, SinglePersonPicksTheConsistentDetectionAndDropsAWrongView) {
  const auto cams = ring(4);
  MultiViewKeypoints2D kp;
  kp.resize(4, 1, 2, 17);
  kp.layout = "coco17";
  for (int c = 0; c < 4; ++c) kp.camera_names[c] = cams[c].name;
  const auto person = skeleton(Eigen::Vector3d(0, 0, 0.3), 0.5);
  for (int c = 0; c < 4; ++c) put(kp, cams, 0, c == 1 ? 1 : 0, c, person);
  put(kp, cams, 0, 0, 1, skeleton(Eigen::Vector3d(0.7, 0.4, 0.3), 2.5));  // someone else in view 1, slot 0
  const TriangulationResult r = triangulate_sequence(cams, kp, {}, {});
  ASSERT_EQ(r.persons.size(), 1u);
  EXPECT_EQ(r.selection[0][1], 1);  // view 1 uses slot 1
  for (int k = 0; k < 17; ++k) {
    const float* x = &r.persons[0].keypoints[3 * k];
    EXPECT_LT((Eigen::Vector3d(x[0], x[1], x[2]) - person[k]).norm(), 1e-4);
  }
}

// One detection per view: a frame whose person is far from the previous frame's (a 2 m jump, as a bad frame
// of a real detector can look) still belongs to the one output person instead of starting a new track.
TEST(Sequence, SinglePersonInputKeepsOneTrackAcrossJumps) {
  const auto cams = ring(4);
  const int64_t F = 3;
  MultiViewKeypoints2D kp;
  kp.resize(4, F, 1, 17);
  kp.layout = "coco17";
  for (int c = 0; c < 4; ++c) kp.camera_names[c] = cams[c].name;
  std::vector<std::vector<Eigen::Vector3d>> truth = {skeleton(Eigen::Vector3d(0, 0, 0.3), 0.5),
                                                     skeleton(Eigen::Vector3d(1.5, 1.2, 0.3), 0.5),
                                                     skeleton(Eigen::Vector3d(0.1, 0, 0.3), 0.5)};
  for (int64_t f = 0; f < F; ++f)
    for (int c = 0; c < 4; ++c) put(kp, cams, f, 0, c, truth[f]);
  const TriangulationResult r = triangulate_sequence(cams, kp, {}, {});
  ASSERT_EQ(r.persons.size(), 1u);
  EXPECT_EQ(r.summary.points_valid, F * 17);
  for (int64_t f = 0; f < F; ++f)
    for (int k = 0; k < 17; ++k) {
      const float* x = &r.persons[0].keypoints[3 * (f * 17 + k)];
      EXPECT_LT((Eigen::Vector3d(x[0], x[1], x[2]) - truth[f][k]).norm(), 1e-4) << f << " " << k;
    }
}

TEST(Sequence, UndistortOption) {
  const auto cams = ring(3, true);
  MultiViewKeypoints2D kp;
  kp.resize(3, 1, 1, 17);
  kp.layout = "coco17";
  for (int c = 0; c < 3; ++c) kp.camera_names[c] = cams[c].name;
  const auto person = skeleton(Eigen::Vector3d(0.1, 0, 0.3), 0.5);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 17; ++k) {
      const Eigen::Vector2d p = cams[c].project(person[k], true);
      float* d = kp.at(c, 0, 0, k);
      d[0] = static_cast<float>(p.x());
      d[1] = static_cast<float>(p.y());
      d[2] = 1.f;
    }
  TriangulationOptions opt;
  opt.undistort = true;
  const auto r = triangulate_sequence(cams, kp, opt);
  double worst = 0;
  for (int k = 0; k < 17; ++k) {
    const float* x = &r.persons[0].keypoints[3 * k];
    worst = std::max(worst, (Eigen::Vector3d(x[0], x[1], x[2]) - person[k]).norm());
  }
  EXPECT_LT(worst, 1e-4);
  opt.undistort = false;  // without undistortion the distorted pixels bias the points
  const auto r2 = triangulate_sequence(cams, kp, opt);
  double worst2 = 0;
  for (int k = 0; k < 17; ++k) {
    if (!(r2.persons[0].confidence[k] > 0)) continue;
    const float* x = &r2.persons[0].keypoints[3 * k];
    worst2 = std::max(worst2, (Eigen::Vector3d(x[0], x[1], x[2]) - person[k]).norm());
  }
  EXPECT_GT(worst2, 1e-3);
}

TEST(Sequence, MatchCameras) {
  EXPECT_EQ(match_cameras({"a", "b"}, {"b", "a"}), (std::vector<int>{1, 0}));
  EXPECT_EQ(match_cameras({"cam_01", "cam_02", "cam_10"}, {"cam10_json", "cam01_json", "cam02_json"}),
            (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(match_cameras({"left", "right"}, {"x", "y"}), (std::vector<int>{0, 1}));  // by order, warned
  try {
    match_cameras({"cam_01", "cam_02", "cam_03"}, {"cam01_json", "cam02_json"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

TEST(Sequence, FormatSummaryMentionsEveryCamera) {
  TriangulationSummary s;
  s.frames = 3;
  s.points = 10;
  s.points_valid = 9;
  s.cameras = {{"cam_a", 5, 4, 1, 1.5, 2.5}, {"cam_b", 5, 5, 0, 0.5, 0.9}};
  const std::string t = format_summary(s);
  EXPECT_NE(t.find("90.0%"), std::string::npos) << t;
  EXPECT_NE(t.find("cam_a"), std::string::npos);
  EXPECT_NE(t.find("cam_b"), std::string::npos);
}


// MemoryKeypoints2DBlocks, checking that the triangulation reads forward and finishes.
class MemoryBlocks : public MemoryKeypoints2DBlocks {
 public:
  explicit MemoryBlocks(const MultiViewKeypoints2D& all) : MemoryKeypoints2DBlocks(all), frames_(all.frames) {}
  void read(int64_t first, int64_t count, MultiViewKeypoints2D& block) override {
    EXPECT_EQ(first, next_);
    EXPECT_FALSE(finished);
    next_ = first + count;
    MemoryKeypoints2DBlocks::read(first, count, block);
    ++blocks;
  }
  void finish() override {
    EXPECT_EQ(next_, frames_);
    finished = true;
    if (fail_at_finish) throw Error("blocks.npz: CRC mismatch (corrupt file)");
  }
  int blocks = 0;
  bool finished = false, fail_at_finish = false;

 private:
  int64_t frames_ = 0, next_ = 0;
};

void expect_same_result(const TriangulationResult& a, const TriangulationResult& b) {
  ASSERT_EQ(a.persons.size(), b.persons.size());
  for (size_t n = 0; n < a.persons.size(); ++n) {
    const Keypoints3D &x = a.persons[n], &y = b.persons[n];
    EXPECT_EQ(std::memcmp(x.keypoints.data(), y.keypoints.data(), 4 * x.keypoints.size()), 0);  // NaN == NaN
    EXPECT_EQ(x.confidence, y.confidence);
    EXPECT_EQ(std::memcmp(x.reprojection_error.data(), y.reprojection_error.data(), 4 * x.reprojection_error.size()), 0);
    EXPECT_EQ(x.views_used, y.views_used);
    EXPECT_EQ(a.selection[n], b.selection[n]);
  }
  EXPECT_EQ(a.summary.points, b.summary.points);
  EXPECT_EQ(a.summary.points_valid, b.summary.points_valid);
  EXPECT_EQ(a.summary.mean_error_px, b.summary.mean_error_px);
  for (size_t c = 0; c < a.summary.cameras.size(); ++c) {
    EXPECT_EQ(a.summary.cameras[c].used, b.summary.cameras[c].used);
    EXPECT_EQ(a.summary.cameras[c].dropped, b.summary.cameras[c].dropped);
    EXPECT_EQ(a.summary.cameras[c].p95_error_px, b.summary.cameras[c].p95_error_px);
  }
}

// A long input read in blocks gives the result of the whole input, whatever the block size: persons who come and
// go, a distractor, noise, a wrong view, with and without undistortion, one output or every track.
TEST(Sequence, BlocksOfFramesGiveTheResultOfTheWholeInput) {
  const auto cams = ring(4, true);
  const int64_t F = 40, P = 3;
  MultiViewKeypoints2D kp;
  kp.resize(4, F, P, 17);
  kp.layout = "coco17";
  kp.fps = 50;
  for (int c = 0; c < 4; ++c) kp.camera_names[c] = cams[c].name;
  std::mt19937 rng(3);
  std::normal_distribution<double> px(0.0, 1.5);
  for (int64_t f = 0; f < F; ++f)
    for (int c = 0; c < 4; ++c) {
      int slot = 0;
      put(kp, cams, f, slot++, c, skeleton(Eigen::Vector3d(-0.5 + 0.01 * f, 0, 0.2), 0.0));
      if (f >= 10 && f < 30 && c != 3) put(kp, cams, f, slot++, c, skeleton(Eigen::Vector3d(0.6, 0.02 * f, 0.2), 1.0));
      if (f >= 25 && c < 2) put(kp, cams, f, slot++, c, skeleton(Eigen::Vector3d(0.1, 0.9, 0.2), 2.0));
      for (int64_t p = 0; p < slot; ++p) {
        kp.person_id(c, f, p) = static_cast<int32_t>(p);
        for (int k = 0; k < 17; ++k) {
          float* d = kp.at(c, f, p, k);
          d[0] += static_cast<float>(px(rng));
          d[1] += static_cast<float>(px(rng));
          if ((f + k + c) % 13 == 0) d[0] += 80.f;  // a wrong view now and then
        }
      }
    }
  for (bool undistort : {false, true})
    for (int persons : {1, 0}) {
      SCOPED_TRACE(fmt::format("undistort {} persons {}", undistort, persons));
      TriangulationOptions o;
      o.undistort = undistort;
      PersonSelectionOptions sel;
      sel.max_persons = persons;
      const TriangulationResult whole = triangulate_sequence(cams, kp, o, sel);
      EXPECT_EQ(whole.persons.size(), persons == 1 ? 1u : 3u);
      EXPECT_GT(whole.summary.points_valid, F * 17 / 2);
      for (int64_t block : {1, 7, 256}) {
        SCOPED_TRACE(block);
        MemoryBlocks blocks(kp);
        const TriangulationResult r = triangulate_sequence(cams, blocks, o, sel, false, block);
        EXPECT_EQ(blocks.blocks, (F + block - 1) / block);
        EXPECT_TRUE(blocks.finished);
        expect_same_result(whole, r);
      }
    }
  // The source's late error (its CRC) comes out of the triangulation, after the last block.
  MemoryBlocks bad(kp);
  bad.fail_at_finish = true;
  EXPECT_THROW(triangulate_sequence(cams, bad, {}, {}, false, 16), Error);
  EXPECT_EQ(bad.blocks, 3);
}

}  // namespace
}  // namespace skelformer
