// Whole-file reads and atomic writes. A failed or interrupted write never leaves a half-written file under
// the target name: data goes to a temporary file beside it, which is renamed over the target only when
// complete.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

namespace skelformer {

/// Reads a whole file; throws Error naming the path when it cannot be opened or read.
std::string read_file(const std::string& path);

/// Writes `bytes` to `path` atomically (temporary file + rename). Creates no directories.
void write_file_atomic(const std::string& path, const std::string& bytes);

/// An atomic write made piece by piece, for files too large to assemble in memory first: the bytes go to
/// `<path>.tmp.<pid>` (the name write_file_atomic uses), and commit() renames it over `path`. Destroyed without
/// a successful commit() (an error on the way, an exception in the caller), it closes and removes the
/// temporary, so `path` is never half-written and no temporary is left behind. Errors name `path`.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  /// Appends n bytes.
  void write(const void* data, size_t n);
  /// Overwrites n bytes already written, starting at `offset` (e.g. a header's sizes once they are known); the
  /// next write() still appends.
  void write_at(uint64_t offset, const void* data, size_t n);
  /// Bytes appended so far (the offset of the next write()).
  uint64_t size() const { return size_; }
  /// Flushes, closes and renames the temporary over `path`.
  void commit();

  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail(const std::string& what);  // removes the temporary and throws Error naming path_
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
  uint64_t size_ = 0;
  bool committed_ = false;
};

/// True when the path exists (file or directory).
bool path_exists(const std::string& path);

}  // namespace skelformer
