// Tests of the robustness benchmark's conditions and reports (accuracy_benchmark.h): the paper's condition list,
// bad values, CSV quoting, the Markdown comparison ratios and the plots. (The protocol itself runs in the ctest
// bench_accuracy_reduced on real data.)
#include "skelformer/train/accuracy_benchmark.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

AccuracyRow row(const std::string& solver, const AccuracyCondition& c, double mpjpe, double mpvpe, double seconds) {
  AccuracyRow r;
  r.solver = solver;
  r.condition = c;
  r.frames = 100;
  r.mpjpe_mm = mpjpe, r.mpvpe_mm = mpvpe, r.pa_mpjpe_mm = mpjpe, r.pa_mpvpe_mm = mpvpe;
  r.pck150 = 1, r.auc = 0.9, r.seconds = seconds;
  r.input_mpjpe_mm = 1.6 * 1000 * c.noise_m;
  return r;
}

TEST(AccuracyBenchmark, ConditionsFollowThePaper) {
  auto c = accuracy_conditions({0, 5, 10, 15, 20, 30, 40, 50}, {0, 0.1, 0.2, 0.3, 0.4, 0.5}, true);
  ASSERT_EQ(c.size(), 15u);
  EXPECT_EQ(c[7].sweep, "noise");
  EXPECT_DOUBLE_EQ(c[7].noise_m, 0.05);
  EXPECT_EQ(c[10].sweep, "occlusion");
  EXPECT_DOUBLE_EQ(c[10].occlusion, 0.2);
  EXPECT_DOUBLE_EQ(c[10].noise_m, 0.0);
  EXPECT_TRUE(c[14].end_effectors);
  EXPECT_EQ(end_effector_keypoints().size(), 7u);
  EXPECT_THROW(accuracy_conditions({-1}, {}, false), Error);
  EXPECT_THROW(accuracy_conditions({}, {1.0}, false), Error);
}

TEST(AccuracyBenchmark, ReportsQuoteLabelsAndComputeTheRatios) {
  auto c = accuracy_conditions({0, 50}, {0.2}, false);
  std::vector<AccuracyRow> rows = {row("transformer", c[0], 10, 15, 1), row("optim, slow", c[0], 20, 30, 50),
                                   row("transformer", c[1], 30, 40, 1), row("optim, slow", c[1], 60, 100, 50),
                                   row("transformer", c[2], 12, 18, 1), row("optim, slow", c[2], 48, 36, 50)};
  const std::string csv = accuracy_csv(rows);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7);
  EXPECT_NE(csv.find("\"optim, slow\",noise,50,"), std::string::npos) << csv;
  const std::string md = accuracy_markdown(rows);
  // transformer / optim: MPJPE 30/60 and MPVPE 40/100 at 50 mm, 12/48 and 18/36 at 20 % occlusion, time 50x.
  EXPECT_NE(md.find("| optim, slow | 0.50 | 0.40 | 0.25 | 0.50 | 50x |"), std::string::npos) << md;
  auto dir = std::filesystem::temp_directory_path() / "skelformer_accuracy_plots";
  std::filesystem::create_directories(dir);
  auto pngs = write_accuracy_plots(rows, (dir / "acc").string());
  ASSERT_EQ(pngs.size(), 2u);
  for (const auto& p : pngs) {
    std::ifstream f(p, std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << p;
  }
}

TEST(AccuracyBenchmark, RefusesToRunWithoutWork) {
  AccuracyBenchOptions o;
  o.conditions = accuracy_conditions({0}, {}, false);
  EXPECT_THROW(run_accuracy_benchmark({}, {}, o), Error);
}

}  // namespace
}  // namespace skelformer
