#include "skelformer/train/checkpoint_files.h"

#include <filesystem>
#include <vector>

#include "skelformer/core/check.h"
#include "skelformer/core/log.h"

namespace skelformer {
namespace fs = std::filesystem;

std::string checkpoint_staging_dir(const std::string& out_dir) { return (fs::path(out_dir) / "checkpoint.next").string(); }
std::string checkpoint_commit_dir(const std::string& out_dir) { return (fs::path(out_dir) / "checkpoint.commit").string(); }

namespace {

void remove_all_or_throw(const std::string& path, const char* what) {
  std::error_code ec;
  fs::remove_all(path, ec);
  SF_THROW_IF(ec && fs::exists(path), "{}: cannot remove the {} ({})", path, what, ec.message());
}

// Moves every file of the commit folder into out_dir, then removes the folder. Idempotent: a file already moved
// is no longer in the folder, so a second call after an interruption finishes the rest.
void finish_commit(const std::string& out_dir, const std::string& commit) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(commit)) files.push_back(e.path());
  for (const auto& f : files) {
    const fs::path to = fs::path(out_dir) / f.filename();
    std::error_code ec;
    fs::rename(f, to, ec);
    SF_THROW_IF(ec, "{}: cannot move the checkpoint file {} into place ({})", to.string(), f.string(), ec.message());
  }
  std::error_code ec;
  fs::remove(commit, ec);
  SF_THROW_IF(ec, "{}: cannot remove the emptied checkpoint folder ({})", commit, ec.message());
}

}  // namespace

void commit_checkpoint(const std::string& out_dir, const std::function<void(const std::string& dir)>& write) {
  const std::string next = checkpoint_staging_dir(out_dir), commit = checkpoint_commit_dir(out_dir);
  SF_THROW_IF(fs::exists(commit), "{}: a committed checkpoint is still being moved into place (recover_checkpoint "
              "finishes it)", commit);
  remove_all_or_throw(next, "unfinished checkpoint of an earlier run");
  std::error_code ec;
  fs::create_directories(next, ec);
  SF_THROW_IF(ec, "{}: cannot create the checkpoint staging folder ({})", next, ec.message());
  try {
    write(next);
  } catch (...) {
    fs::remove_all(next, ec);
    throw;
  }
  fs::rename(next, commit, ec);  // the commit: from here on the new checkpoint is the valid one
  SF_THROW_IF(ec, "{}: cannot commit the checkpoint written in {} ({})", commit, next, ec.message());
  finish_commit(out_dir, commit);
}

bool recover_checkpoint(const std::string& out_dir, const std::vector<std::string>& names) {
  if (!fs::is_directory(out_dir)) return false;
  const std::string next = checkpoint_staging_dir(out_dir), commit = checkpoint_commit_dir(out_dir);
  bool finished = false;
  if (fs::is_directory(commit)) {
    log_info(fmt::format("train: finishing the checkpoint an interrupted run committed ({})", commit));
    finish_commit(out_dir, commit);
    finished = true;
  }
  if (fs::exists(next)) {
    log_info(fmt::format("train: discarding the unfinished checkpoint of an interrupted run ({})", next));
    remove_all_or_throw(next, "unfinished checkpoint of an earlier run");
  }
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(out_dir)) {
    const std::string n = e.path().filename().string();
    for (const auto& name : names)
      if (n.size() > name.size() + 5 && n.compare(0, name.size() + 5, name + ".tmp.") == 0) stale.push_back(e.path());
  }
  for (const auto& p : stale) {
    std::error_code ec;
    fs::remove(p, ec);
  }
  return finished;
}

}  // namespace skelformer
