// Training checkpoints as one unit. A resume needs last.npz, last.optim.pt and state.json from the same iteration,
// but three files cannot be replaced by one atomic rename. So a checkpoint is written into `checkpoint.next/`
// under its final names, committed by renaming that folder to `checkpoint.commit/` (the one atomic step), and then
// its files are moved into the output folder and the empty folder removed. A run killed before the commit leaves
// the previous checkpoint whole (recover_checkpoint discards checkpoint.next/); one killed after it leaves
// checkpoint.commit/, whose files recover_checkpoint moves into place before anything reads them.
#pragma once

#include <functional>
#include <vector>
#include <string>

namespace skelformer {

/// The staging and commit folders inside an output folder.
std::string checkpoint_staging_dir(const std::string& out_dir);
std::string checkpoint_commit_dir(const std::string& out_dir);

/// Writes one checkpoint: `write(dir)` writes its files into the (empty) staging folder `dir`, then the set is
/// committed and moved into `out_dir`, replacing the previous files of the same names. When `write` throws, the
/// staging folder is removed and the previous checkpoint stays as it was.
void commit_checkpoint(const std::string& out_dir, const std::function<void(const std::string& dir)>& write);

/// Repairs what an interrupted run left in `out_dir`: finishes a committed checkpoint (moves the files still in
/// checkpoint.commit/ into place), discards an uncommitted one (checkpoint.next/) and removes the temporaries of
/// atomic writes (`<name>.tmp.<pid>` of `names`). Returns true when it finished a committed checkpoint.
bool recover_checkpoint(const std::string& out_dir, const std::vector<std::string>& names);

}  // namespace skelformer
