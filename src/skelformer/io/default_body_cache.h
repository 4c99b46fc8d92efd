// The default body, generated once per machine and then read from a cache file, so that commands start in a
// fraction of a second instead of the ~3.5 s the generator takes.
//
// The file is <dir>/default_body-<key>.npz with <dir> = $SKELFORMER_CACHE, else $XDG_CACHE_HOME/skelformer, else
// $HOME/.cache/skelformer. <key> is a hash of the generator's sources (the body module, computed by CMake at
// configure time, which reruns when one of them changes) and of this file format, so a changed generator never
// reads an old body. The file is the generator's output bit for bit (float32 arrays, stored uncompressed; the
// all-zero pose correctives are not stored). A missing, unreadable or inconsistent file is regenerated (with a
// warning for the last two); a cache directory that cannot be written only costs the generation time.
// SKELFORMER_CACHE=off turns the cache off.
#pragma once

#include <string>

#include "skelformer/body/body_model.h"
#include "skelformer/io/body_arrays.h"  // default_body_cache_path(), and the file's reader

namespace skelformer {

/// The default body from the cache file, generating it (and writing the file) when needed.
BodyModel load_default_body_cached();

/// Writes / reads the cache format (exposed for tests). read_default_body_cache throws Error naming the file and
/// the array when it is not a complete default body.
void write_default_body_cache(const BodyModel& body, const std::string& path);
BodyModel read_default_body_cache(const std::string& path);

}  // namespace skelformer
