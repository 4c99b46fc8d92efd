#include "skelformer/train/checkpoint_files.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"

namespace skelformer {
namespace {
namespace fs = std::filesystem;

const std::vector<std::string> kNames = {"last.npz", "last.optim.pt", "state.json", "best.npz"};

class CheckpointFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("sf_checkpoint_test_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  void put(const std::string& p, const std::string& text) const {
    fs::create_directories(fs::path(p).parent_path());
    std::ofstream(p, std::ios::binary) << text;
  }
  // The three files of a checkpoint of iteration `it`.
  void write_set(const std::string& d, int it) const {
    for (const char* n : {"last.npz", "last.optim.pt", "state.json"}) put(d + "/" + n, std::to_string(it));
  }
  void expect_set(int it) const {
    for (const char* n : {"last.npz", "last.optim.pt", "state.json"}) EXPECT_EQ(read_file(path(n)), std::to_string(it)) << n;
    EXPECT_FALSE(fs::exists(checkpoint_staging_dir(dir_)));
    EXPECT_FALSE(fs::exists(checkpoint_commit_dir(dir_)));
  }
  std::string dir_;
};

TEST_F(CheckpointFiles, CommitReplacesTheWholeSet) {
  commit_checkpoint(dir_, [&](const std::string& d) { write_set(d, 1); });
  expect_set(1);
  commit_checkpoint(dir_, [&](const std::string& d) { write_set(d, 2); });
  expect_set(2);
}

TEST_F(CheckpointFiles, AFailedWriteKeepsThePreviousCheckpoint) {
  commit_checkpoint(dir_, [&](const std::string& d) { write_set(d, 1); });
  EXPECT_THROW(commit_checkpoint(dir_,
                                 [&](const std::string& d) {
                                   put(d + "/last.npz", "2");
                                   SF_THROW("disk full");
                                 }),
               Error);
  expect_set(1);
}

// Killed while writing the new set (before the commit): the old set is whole, the staging folder is discarded.
TEST_F(CheckpointFiles, RecoveryDiscardsAnUncommittedCheckpoint) {
  write_set(dir_, 1);
  put(checkpoint_staging_dir(dir_) + "/last.npz", "2");
  EXPECT_FALSE(recover_checkpoint(dir_, kNames));
  expect_set(1);
}

// Killed after the commit, with one file moved into place and two still in checkpoint.commit/: recovery moves the
// rest, so all three are the new iteration's (a resume never pairs new weights with an old state).
TEST_F(CheckpointFiles, RecoveryFinishesACommittedCheckpoint) {
  write_set(dir_, 1);
  const std::string commit = checkpoint_commit_dir(dir_);
  write_set(commit, 2);
  fs::rename(commit + "/last.npz", path("last.npz"));
  EXPECT_TRUE(recover_checkpoint(dir_, kNames));
  expect_set(2);
  commit_checkpoint(dir_, [&](const std::string& d) { write_set(d, 3); });  // and the next commit works
  expect_set(3);
}

TEST_F(CheckpointFiles, RecoveryRemovesTemporariesOnly) {
  write_set(dir_, 1);
  put(path("last.npz.tmp.12345"), "half");
  put(path("best.npz.tmp.7"), "half");
  put(path("notes.txt"), "mine");
  recover_checkpoint(dir_, kNames);
  EXPECT_FALSE(fs::exists(path("last.npz.tmp.12345")));
  EXPECT_FALSE(fs::exists(path("best.npz.tmp.7")));
  EXPECT_TRUE(fs::exists(path("notes.txt")));
  expect_set(1);
}

TEST_F(CheckpointFiles, RecoveryOfAMissingFolderDoesNothing) {
  EXPECT_FALSE(recover_checkpoint(dir_ + "/absent", kNames));
  EXPECT_FALSE(fs::exists(dir_ + "/absent"));
}

}  // namespace
}  // namespace skelformer
