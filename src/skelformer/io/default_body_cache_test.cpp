#include "skelformer/io/default_body_cache.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>

#include "skelformer/body/default_body.h"
#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"

namespace skelformer {
namespace {
namespace fs = std::filesystem;

void expect_same_body(const BodyModel& a, const BodyModel& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.gender, b.gender);
  EXPECT_EQ(a.family, b.family);
  EXPECT_EQ(a.parents, b.parents);
  for (auto [x, y] : {std::pair{&a.v_template, &b.v_template}, {&a.shapedirs, &b.shapedirs}, {&a.posedirs, &b.posedirs},
                      {&a.J_regressor, &b.J_regressor}, {&a.weights, &b.weights}, {&a.faces, &b.faces}})
    EXPECT_TRUE(torch::equal(*x, *y));  // bit for bit
  ASSERT_EQ(a.keypoint_regressors.size(), b.keypoint_regressors.size());
  for (const auto& [layout, r] : a.keypoint_regressors) {
    ASSERT_TRUE(b.keypoint_regressors.count(layout)) << layout;
    EXPECT_EQ(r.names, b.keypoint_regressors.at(layout).names);
    EXPECT_TRUE(torch::equal(r.matrix, b.keypoint_regressors.at(layout).matrix)) << layout;
  }
}

TEST(DefaultBodyCache, RoundTripsTheGeneratorsOutputBitForBit) {
  const auto path = (fs::temp_directory_path() / "sf_default_body_cache_test.npz").string();
  auto body = make_default_body();
  write_default_body_cache(body, path);
  expect_same_body(body, read_default_body_cache(path));
  // A truncated file is an error that names it.
  auto bytes = read_file(path);
  write_file_atomic(path, bytes.substr(0, bytes.size() / 2));
  try {
    read_default_body_cache(path);
    FAIL() << "a truncated cache was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  fs::remove(path);
}

TEST(DefaultBodyCache, WritesOnceThenReadsAndRegeneratesABrokenFile) {
  const auto dir = fs::temp_directory_path() / "sf_default_body_cache_dir";
  fs::remove_all(dir);
  ::setenv("SKELFORMER_CACHE", dir.c_str(), 1);
  const std::string path = default_body_cache_path();
  EXPECT_EQ(fs::path(path).parent_path(), dir);
  auto reference = make_default_body();
  expect_same_body(reference, load_default_body_cached());  // generated, written
  ASSERT_TRUE(path_exists(path));
  const auto written = fs::last_write_time(path);
  expect_same_body(reference, load_default_body_cached());  // read
  EXPECT_EQ(fs::last_write_time(path), written);
  write_file_atomic(path, "not an npz");
  expect_same_body(reference, load_default_body_cached());  // regenerated and rewritten
  expect_same_body(reference, read_default_body_cache(path));
  ::setenv("SKELFORMER_CACHE", "off", 1);
  EXPECT_EQ(default_body_cache_path(), "");
  ::unsetenv("SKELFORMER_CACHE");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skelformer
