// TF.js graph model: model.json and its weight shards (detect/tfjs_model.h TfjsGraphModel::load). The input
// holds model.json, then each shard after a line "#shard <file name>".
#include "fuzz_target.h"
#include "skelformer/detect/tfjs_model.h"

SF_FUZZ_TARGET(tfjs_model) {
  const std::string dir = skelformer::fuzz::fresh_dir();
  auto parts = skelformer::fuzz::split_parts(in.text(), "\n#shard ", 5);
  const std::string path = skelformer::fuzz::write_file(dir, "model/model.json", parts[0]);
  for (size_t i = 1; i < parts.size(); ++i) {
    std::string_view part = parts[i];
    size_t eol = part.find('\n');
    std::string name(part.substr(0, eol));
    // A shard name the manifest could list: a short plain file name (others are not this parser's concern).
    const bool plain = !name.empty() && name.size() <= 64 && name != "model.json" && name[0] != '.' &&
                       name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") ==
                           std::string::npos;
    if (!plain) continue;
    skelformer::fuzz::write_file(dir, "model/" + name, eol == std::string_view::npos ? "" : part.substr(eol + 1));
  }
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::TfjsGraphModel::load(path); });
}
