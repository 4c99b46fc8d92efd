#include "skelformer/core/file_io.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "skelformer/core/check.h"

namespace skelformer {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  SF_THROW_IF(!in, "{}: cannot open for reading ({})", path, std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  SF_THROW_IF(in.bad(), "{}: read error", path);
  return ss.str();
}

AtomicFileWriter::AtomicFileWriter(const std::string& path)
    : path_(path), tmp_(path + ".tmp." + std::to_string(::getpid())) {
  f_ = std::fopen(tmp_.c_str(), "wb");
  SF_THROW_IF(!f_, "{}: cannot open for writing ({})", path_, std::strerror(errno));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  if (f_) std::fclose(f_);
  std::remove(tmp_.c_str());
}

void AtomicFileWriter::fail(const std::string& what) {
  const int e = errno;
  if (f_) std::fclose(f_);
  f_ = nullptr;
  std::remove(tmp_.c_str());
  SF_THROW("{}: {} ({})", path_, what, std::strerror(e));
}

void AtomicFileWriter::write(const void* data, size_t n) {
  SF_CHECK(f_ && !committed_);
  if (n == 0) return;
  const size_t got = std::fwrite(data, 1, n, f_);
  if (got != n) fail(fmt::format("write failed after {} of {} bytes", size_ + got, size_ + n));
  size_ += n;
}

void AtomicFileWriter::write_at(uint64_t offset, const void* data, size_t n) {
  SF_CHECK(f_ && !committed_ && offset <= size_ && n <= size_ - offset);
  if (n == 0) return;
  if (::fseeko(f_, static_cast<off_t>(offset), SEEK_SET) != 0)
    fail(fmt::format("cannot seek back to byte {} of {}", offset, size_));
  if (std::fwrite(data, 1, n, f_) != n) fail(fmt::format("rewriting {} bytes at byte {} failed", n, offset));
  if (::fseeko(f_, 0, SEEK_END) != 0) fail(fmt::format("cannot seek to the end ({} bytes)", size_));
}

void AtomicFileWriter::commit() {
  SF_CHECK(f_ && !committed_);
  bool ok = std::fflush(f_) == 0;
  ok = (std::fclose(f_) == 0) && ok;
  f_ = nullptr;
  if (!ok) fail(fmt::format("write failed after {} of {} bytes", size_, size_));
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) fail("cannot move the finished file into place");
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  AtomicFileWriter w(path);
  w.write(bytes.data(), bytes.size());
  w.commit();
}

bool path_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace skelformer
