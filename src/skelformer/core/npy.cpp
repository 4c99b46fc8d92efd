#include "skelformer/core/npy.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <numeric>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/log.h"

namespace skelformer {
namespace {

struct DTypeInfo {
  DType dtype;
  char kind;  // NumPy kind character
  size_t size;
};

constexpr DTypeInfo kNumeric[] = {
    {DType::kBool, 'b', 1},    {DType::kInt8, 'i', 1},    {DType::kInt16, 'i', 2},   {DType::kInt32, 'i', 4},
    {DType::kInt64, 'i', 8},   {DType::kUInt8, 'u', 1},   {DType::kUInt16, 'u', 2},  {DType::kUInt32, 'u', 4},
    {DType::kUInt64, 'u', 8},  {DType::kFloat16, 'f', 2}, {DType::kFloat32, 'f', 4}, {DType::kFloat64, 'f', 8},
};

std::string descr_of(DType d, size_t itemsize) {
  switch (d) {
    case DType::kUnicode: return "<U" + std::to_string(itemsize / 4);
    case DType::kBytes: return "|S" + std::to_string(itemsize);
    case DType::kBool: return "|b1";
    default: break;
  }
  for (const auto& i : kNumeric)
    if (i.dtype == d) return std::string(i.size == 1 ? "|" : "<") + i.kind + std::to_string(i.size);
  SF_CHECK(false);
  return {};
}

float half_to_float(uint16_t h) {
  uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, man = h & 0x3ff, bits;
  if (exp == 0) {
    if (man == 0) {
      bits = sign;
    } else {  // subnormal
      exp = 127 - 15 + 1;
      while (!(man & 0x400)) { man <<= 1; --exp; }
      man &= 0x3ff;
      bits = sign | (exp << 23) | (man << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (man << 13);
  } else {
    bits = sign | ((exp - 15 + 127) << 23) | (man << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

template <class T>
T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

double element_as_double(const NpyArray& a, int64_t i) {
  const uint8_t* p = a.bytes.data() + i * a.itemsize;
  switch (a.dtype) {
    case DType::kBool: return *p ? 1.0 : 0.0;
    case DType::kInt8: return load<int8_t>(p);
    case DType::kInt16: return load<int16_t>(p);
    case DType::kInt32: return load<int32_t>(p);
    case DType::kInt64: return double(load<int64_t>(p));
    case DType::kUInt8: return *p;
    case DType::kUInt16: return load<uint16_t>(p);
    case DType::kUInt32: return load<uint32_t>(p);
    case DType::kUInt64: return double(load<uint64_t>(p));
    case DType::kFloat16: return half_to_float(load<uint16_t>(p));
    case DType::kFloat32: return load<float>(p);
    case DType::kFloat64: return load<double>(p);
    default: SF_THROW("{} of dtype {} holds strings, expected numbers", a.source.empty() ? "array" : a.source,
                      dtype_name(a.dtype, a.itemsize));
  }
}

int64_t element_as_int(const NpyArray& a, int64_t i) {
  const uint8_t* p = a.bytes.data() + i * a.itemsize;
  switch (a.dtype) {
    case DType::kInt64: return load<int64_t>(p);
    case DType::kUInt64: return int64_t(load<uint64_t>(p));
    default: {
      const double v = element_as_double(a, i);
      // 2^63 is exact in double; the cast of a value outside [-2^63, 2^63) (or NaN) is undefined.
      SF_THROW_IF(!(v >= -9223372036854775808.0 && v < 9223372036854775808.0), "{}: element {} is {}, expected an integer",
                  a.source.empty() ? "array" : a.source, i, v);
      return static_cast<int64_t>(v);
    }
  }
}

// --- header parsing: "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }" ---
std::string dict_value(const std::string& h, const std::string& key, const std::string& what) {
  auto k = h.find("'" + key + "'");
  SF_THROW_IF(k == std::string::npos, "{}: npy header lacks '{}' (header: {})", what, key, h);
  auto colon = h.find(':', k);
  SF_THROW_IF(colon == std::string::npos, "{}: malformed npy header: {}", what, h);
  size_t s = colon + 1;
  while (s < h.size() && h[s] == ' ') ++s;
  SF_THROW_IF(s >= h.size(), "{}: malformed npy header: {}", what, h);
  if (h[s] == '\'') {
    auto e = h.find('\'', s + 1);
    SF_THROW_IF(e == std::string::npos, "{}: malformed npy header: {}", what, h);
    return h.substr(s + 1, e - s - 1);
  }
  if (h[s] == '(') {
    auto e = h.find(')', s);
    SF_THROW_IF(e == std::string::npos, "{}: malformed npy header: {}", what, h);
    return h.substr(s + 1, e - s - 1);
  }
  auto e = h.find_first_of(",}", s);
  return h.substr(s, e - s);
}

void swap_bytes(std::vector<uint8_t>& b, size_t unit) {
  if (unit <= 1) return;
  for (size_t i = 0; i + unit <= b.size(); i += unit) std::reverse(b.begin() + i, b.begin() + i + unit);
}

std::vector<uint8_t> fortran_to_c(const std::vector<uint8_t>& src, const std::vector<int64_t>& shape,
                                  size_t itemsize) {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  std::vector<uint8_t> dst(src.size());
  size_t nd = shape.size();
  std::vector<int64_t> idx(nd, 0), fstride(nd, 1);
  for (size_t d = 1; d < nd; ++d) fstride[d] = fstride[d - 1] * shape[d - 1];
  for (int64_t c = 0; c < n; ++c) {  // idx is the C-order multi-index of element c
    int64_t f = 0;
    for (size_t d = 0; d < nd; ++d) f += idx[d] * fstride[d];
    std::memcpy(&dst[c * itemsize], &src[f * itemsize], itemsize);
    for (size_t d = nd; d-- > 0;) {
      if (++idx[d] < shape[d]) break;
      idx[d] = 0;
    }
  }
  return dst;
}

// --- zip ---
// Readers of little-endian fields; a field that would end past the buffer is an Error (read_npz and parse_npy
// add the file name), so a corrupt offset can never read outside it.
void need_bytes(const std::string& s, size_t o, size_t n) {
  SF_THROW_IF(o > s.size() || s.size() - o < n, "truncated or corrupt data: a {}-byte field at offset {} lies past "
              "the end ({} bytes)", n, o, s.size());
}
// True when [o, o + n) lies inside a file of `size` bytes (no overflow for any o, n).
bool inside(uint64_t size, uint64_t o, uint64_t n) { return o <= size && n <= size - o; }
uint16_t rd16(const std::string& s, size_t o) {
  need_bytes(s, o, 2);
  return uint16_t(uint8_t(s[o]) | (uint8_t(s[o + 1]) << 8));
}
uint32_t rd32(const std::string& s, size_t o) { return uint32_t(rd16(s, o)) | (uint32_t(rd16(s, o + 2)) << 16); }
uint64_t rd64(const std::string& s, size_t o) { return uint64_t(rd32(s, o)) | (uint64_t(rd32(s, o + 4)) << 32); }
void wr16(std::string& s, uint16_t v) { s.push_back(char(v & 0xff)); s.push_back(char(v >> 8)); }
void wr32(std::string& s, uint32_t v) { wr16(s, uint16_t(v & 0xffff)); wr16(s, uint16_t(v >> 16)); }

// CRC-32 of any length (zlib's length argument is 32-bit).
uint32_t crc32_of(uint32_t crc, const uint8_t* p, uint64_t n) {
  while (n > 0) {
    const uInt k = static_cast<uInt>(std::min<uint64_t>(n, uint64_t(1) << 30));
    crc = static_cast<uint32_t>(crc32(crc, p, k));
    p += k;
    n -= k;
  }
  return crc;
}

// How much of a member is read, inflated or deflated at a time.
constexpr size_t kChunk = size_t(1) << 18;

// A zip file read by offset (pread), never whole. Every read is bounds-checked against the file's size with
// the messages of the in-memory field readers above, so a corrupt offset is an Error, never a read elsewhere.
class ZipFileReader {
 public:
  explicit ZipFileReader(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    SF_THROW_IF(fd_ < 0, "{}: cannot open for reading ({})", path, std::strerror(errno));
    struct stat st;
    if (::fstat(fd_, &st) != 0) {
      const int e = errno;
      ::close(fd_);
      SF_THROW("{}: cannot read ({})", path, std::strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd_);
      SF_THROW("{}: not a regular file{}, expected an npz file", path, S_ISDIR(st.st_mode) ? " (a folder)" : "");
    }
    size_ = static_cast<uint64_t>(st.st_size);
  }
  ~ZipFileReader() { ::close(fd_); }
  ZipFileReader(const ZipFileReader&) = delete;
  ZipFileReader& operator=(const ZipFileReader&) = delete;

  uint64_t size() const { return size_; }
  void read_into(uint64_t o, uint64_t n, void* out) const {
    SF_THROW_IF(!inside(size_, o, n), "truncated or corrupt data: a {}-byte field at offset {} lies past the end ({} "
                "bytes)", n, o, size_);
    auto* p = static_cast<uint8_t*>(out);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, p, static_cast<size_t>(std::min<uint64_t>(n, uint64_t(1) << 30)),
                                  static_cast<off_t>(o));
      if (got < 0 && errno == EINTR) continue;
      SF_THROW_IF(got <= 0, "{}: read error at byte {} ({})", path_, o, got < 0 ? std::strerror(errno) : "file shrank");
      p += got;
      o += static_cast<uint64_t>(got);
      n -= static_cast<uint64_t>(got);
    }
  }
  std::string read(uint64_t o, uint64_t n) const {
    SF_THROW_IF(!inside(size_, o, n), "truncated or corrupt data: a {}-byte field at offset {} lies past the end ({} "
                "bytes)", n, o, size_);
    std::string s(static_cast<size_t>(n), '\0');
    read_into(o, n, s.data());
    return s;
  }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

// Bytes [base, base + data.size()) of a file, read with the file's offsets (a field that lies outside them is
// an Error naming its file offset).
struct FileBytes {
  std::string data;
  uint64_t base = 0;
  uint64_t file_size = 0;
  bool has(uint64_t o, uint64_t n) const { return o >= base && inside(data.size(), o - base, n); }
  void need(uint64_t o, uint64_t n) const {
    SF_THROW_IF(!has(o, n), "truncated or corrupt data: a {}-byte field at offset {} lies past the end ({} bytes)", n,
                o, file_size);
  }
  uint16_t u16(uint64_t o) const { need(o, 2); return rd16(data, size_t(o - base)); }
  uint32_t u32(uint64_t o) const { need(o, 4); return rd32(data, size_t(o - base)); }
  uint64_t u64(uint64_t o) const { need(o, 8); return rd64(data, size_t(o - base)); }
};

// Inflates the raw deflate member at [offset, offset + csize) of `f`, which must give exactly `usize` bytes, into
// `dest` (usize bytes) or, when dest is null, into a small scratch buffer (only its CRC is wanted). The input is
// read kChunk bytes at a time. Returns the CRC-32 of the output.
uint32_t inflate_member(const ZipFileReader& f, uint64_t offset, uint64_t csize, uint64_t usize, uint8_t* dest,
                        const std::string& what) {
  // Deflate expands at most ~1032:1, so a larger claim is a corrupt (or hostile) header, refused before the
  // output buffer is allocated; zlib's counters are 32-bit.
  SF_THROW_IF(usize > 1032 * uint64_t(csize) + 1024 || usize >= 0xffffffffu || csize >= 0xffffffffu,
              "{}: corrupt zip member: {} compressed bytes cannot inflate to the {} bytes its header claims", what,
              csize, usize);
  z_stream zs{};
  SF_THROW_IF(inflateInit2(&zs, -MAX_WBITS) != Z_OK, "{}: zlib init failed", what);
  struct End {
    z_stream* zs;
    ~End() { inflateEnd(zs); }
  } end{&zs};
  std::vector<uint8_t> in(static_cast<size_t>(std::min<uint64_t>(csize, kChunk)));
  std::vector<uint8_t> scratch(dest ? 0 : static_cast<size_t>(std::min<uint64_t>(std::max<uint64_t>(usize, 1), kChunk)));
  uint8_t none = 0;  // zlib wants an output pointer even when there is no room
  uint64_t read = 0, produced = 0;
  uint32_t crc = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
  int rc = Z_OK;
  for (;;) {
    if (zs.avail_in == 0 && read < csize) {
      const uint64_t n = std::min<uint64_t>(kChunk, csize - read);
      f.read_into(offset + read, n, in.data());
      zs.next_in = in.data();
      zs.avail_in = static_cast<uInt>(n);
      read += n;
    }
    uint8_t* out = dest ? (produced < usize ? dest + produced : &none) : scratch.data();
    zs.next_out = out;
    zs.avail_out = static_cast<uInt>(dest ? usize - produced : std::min<uint64_t>(scratch.size(), usize - produced));
    rc = inflate(&zs, Z_NO_FLUSH);
    const size_t got = static_cast<size_t>(zs.next_out - out);
    crc = crc32_of(crc, out, got);
    produced += got;
    // Z_BUF_ERROR: no progress was possible, i.e. the input ended early or the data inflate to more bytes than
    // the header claims; anything else but Z_OK is corrupt data.
    if (rc != Z_OK) break;
  }
  SF_THROW_IF(rc != Z_STREAM_END || produced != usize, "{}: corrupt deflate data (zlib {}, {} of {} bytes)", what,
              rc, produced, usize);
  return crc;
}

// Feeds one zip member's bytes, as they come, into the CRC and (deflated with Z_BEST_SPEED, or stored) into the
// file. Z_BEST_SPEED: on float arrays (a 4,097-frame solve result, 8 MB) level 1 writes 5 % more bytes than
// zlib's default level 6 in a quarter of the time (0.24 against 0.98 s), and the writing was a fifth of `solve`.
// Deflate's output does not depend on how its input is split between calls without a flush, so the bytes are
// those of deflating the member in one call.
class MemberWriter {
 public:
  MemberWriter(AtomicFileWriter& file, bool compress) : file_(file), compress_(compress) {
    if (compress_) {
      SF_CHECK(deflateInit2(&zs_, Z_BEST_SPEED, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK);
      out_.resize(kChunk);
    }
  }
  ~MemberWriter() {
    if (compress_) deflateEnd(&zs_);
  }
  MemberWriter(const MemberWriter&) = delete;
  MemberWriter& operator=(const MemberWriter&) = delete;

  void put(const uint8_t* p, uint64_t n) {
    crc_ = crc32_of(crc_, p, n);
    if (!compress_) {
      file_.write(p, static_cast<size_t>(n));
      written_ += n;
      return;
    }
    while (n > 0) {
      const uInt k = static_cast<uInt>(std::min<uint64_t>(n, uint64_t(1) << 30));
      zs_.next_in = const_cast<Bytef*>(p);
      zs_.avail_in = k;
      while (zs_.avail_in > 0) run(Z_NO_FLUSH);
      p += k;
      n -= k;
    }
  }
  void put(const std::string& s) { put(reinterpret_cast<const uint8_t*>(s.data()), s.size()); }
  void finish() {
    if (compress_)
      while (run(Z_FINISH) != Z_STREAM_END) {
      }
  }
  uint32_t crc() const { return crc_; }
  uint64_t written() const { return written_; }

 private:
  int run(int flush) {
    zs_.next_out = out_.data();
    zs_.avail_out = static_cast<uInt>(out_.size());
    const int rc = deflate(&zs_, flush);
    SF_CHECK(rc == Z_OK || rc == Z_STREAM_END || rc == Z_BUF_ERROR);
    const size_t n = out_.size() - zs_.avail_out;
    file_.write(out_.data(), n);
    written_ += n;
    return rc;
  }
  AtomicFileWriter& file_;
  bool compress_;
  z_stream zs_{};
  std::vector<uint8_t> out_;
  uint32_t crc_ = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
  uint64_t written_ = 0;
};

// True when .npy bytes declare an object dtype ('|O').
bool is_object_array(const uint8_t* p, size_t n) {
  const std::string b(reinterpret_cast<const char*>(p), std::min<size_t>(n, 12));
  if (b.size() < 12 || b.compare(0, 6, "\x93NUMPY") != 0) return false;
  size_t hlen = uint8_t(b[6]) == 1 ? rd16(b, 8) : rd32(b, 8);
  size_t hstart = uint8_t(b[6]) == 1 ? 10 : 12;
  std::string h(reinterpret_cast<const char*>(p) + hstart, std::min(hlen, n - hstart));
  auto k = h.find("'descr'");
  return k != std::string::npos && h.find("O'", k) != std::string::npos && h.find("O'", k) < h.find(',', k);
}

}  // namespace

std::string dtype_name(DType dtype, size_t itemsize) {
  switch (dtype) {
    case DType::kBool: return "bool";
    case DType::kInt8: return "int8";
    case DType::kInt16: return "int16";
    case DType::kInt32: return "int32";
    case DType::kInt64: return "int64";
    case DType::kUInt8: return "uint8";
    case DType::kUInt16: return "uint16";
    case DType::kUInt32: return "uint32";
    case DType::kUInt64: return "uint64";
    case DType::kFloat16: return "float16";
    case DType::kFloat32: return "float32";
    case DType::kFloat64: return "float64";
    case DType::kUnicode: return "<U" + std::to_string(itemsize / 4);
    case DType::kBytes: return "S" + std::to_string(itemsize);
  }
  return "?";
}

int64_t NpyArray::numel() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

std::string NpyArray::shape_str() const {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

std::vector<double> NpyArray::to_doubles() const {
  std::vector<double> out(numel());
  for (int64_t i = 0; i < numel(); ++i) out[i] = element_as_double(*this, i);
  return out;
}

std::vector<int64_t> NpyArray::to_ints() const {
  std::vector<int64_t> out(numel());
  for (int64_t i = 0; i < numel(); ++i) out[i] = element_as_int(*this, i);
  return out;
}

namespace {
// Checks [first, first + count) against the array (count -1: to the end) and returns the count.
int64_t element_range(const NpyArray& a, int64_t first, int64_t count) {
  const int64_t n = a.numel();
  if (count < 0) count = n - first;
  SF_CHECK(first >= 0 && count >= 0 && first <= n && count <= n - first);
  return count;
}
}  // namespace

void NpyArray::copy_to(double* out, int64_t first, int64_t count) const {
  count = element_range(*this, first, count);
  if (dtype == DType::kFloat64) {
    if (count > 0) std::memcpy(out, bytes.data() + first * 8, size_t(count) * 8);
  } else if (dtype == DType::kFloat32) {
    for (int64_t i = 0; i < count; ++i) out[i] = load<float>(bytes.data() + (first + i) * 4);
  } else {
    for (int64_t i = 0; i < count; ++i) out[i] = element_as_double(*this, first + i);
  }
}

void NpyArray::copy_to(float* out, int64_t first, int64_t count) const {
  count = element_range(*this, first, count);
  if (dtype == DType::kFloat32) {
    if (count > 0) std::memcpy(out, bytes.data() + first * 4, size_t(count) * 4);
  } else if (dtype == DType::kFloat64) {
    for (int64_t i = 0; i < count; ++i) out[i] = static_cast<float>(load<double>(bytes.data() + (first + i) * 8));
  } else {
    for (int64_t i = 0; i < count; ++i) out[i] = static_cast<float>(element_as_double(*this, first + i));
  }
}

void NpyArray::copy_to(int64_t* out, int64_t first, int64_t count) const {
  count = element_range(*this, first, count);
  if (dtype == DType::kInt64) {
    if (count > 0) std::memcpy(out, bytes.data() + first * 8, size_t(count) * 8);
  } else if (dtype == DType::kInt32) {
    for (int64_t i = 0; i < count; ++i) out[i] = load<int32_t>(bytes.data() + (first + i) * 4);
  } else {
    for (int64_t i = 0; i < count; ++i) out[i] = element_as_int(*this, first + i);
  }
}

std::vector<float> NpyArray::to_floats() const {
  std::vector<float> out(static_cast<size_t>(numel()));
  copy_to(out.data());
  return out;
}

std::vector<std::string> NpyArray::to_strings() const {
  SF_THROW_IF(!is_string(), "{} of dtype {} holds numbers, expected strings", source.empty() ? "array" : source,
              dtype_name(dtype, itemsize));
  std::vector<std::string> out;
  out.reserve(numel());
  for (int64_t i = 0; i < numel(); ++i) {
    const uint8_t* p = bytes.data() + i * itemsize;
    std::string s;
    if (dtype == DType::kBytes) {
      s.assign(reinterpret_cast<const char*>(p), itemsize);
      s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
    } else {
      for (size_t k = 0; k < itemsize / 4; ++k) {
        uint32_t c = load<uint32_t>(p + 4 * k);
        if (c == 0) break;
        if (c < 0x80) {
          s.push_back(char(c));
        } else if (c < 0x800) {
          s.push_back(char(0xc0 | (c >> 6)));
          s.push_back(char(0x80 | (c & 0x3f)));
        } else if (c < 0x10000) {
          s.push_back(char(0xe0 | (c >> 12)));
          s.push_back(char(0x80 | ((c >> 6) & 0x3f)));
          s.push_back(char(0x80 | (c & 0x3f)));
        } else {
          s.push_back(char(0xf0 | (c >> 18)));
          s.push_back(char(0x80 | ((c >> 12) & 0x3f)));
          s.push_back(char(0x80 | ((c >> 6) & 0x3f)));
          s.push_back(char(0x80 | (c & 0x3f)));
        }
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

namespace {
template <class T>
NpyArray make_numeric(DType d, const std::vector<T>& v, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = d;
  a.itemsize = sizeof(T);
  a.shape = std::move(shape);
  SF_THROW_IF(a.numel() != int64_t(v.size()), "array of shape {} needs {} values, got {}", a.shape_str(), a.numel(),
              v.size());
  a.bytes.resize(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(a.bytes.data(), v.data(), a.bytes.size());
  return a;
}
}  // namespace

NpyArray NpyArray::from_floats(const std::vector<float>& v, std::vector<int64_t> shape) {
  return make_numeric(DType::kFloat32, v, std::move(shape));
}
NpyArray NpyArray::from_doubles(const std::vector<double>& v, std::vector<int64_t> shape) {
  return make_numeric(DType::kFloat64, v, std::move(shape));
}
NpyArray NpyArray::from_ints(const std::vector<int64_t>& v, std::vector<int64_t> shape) {
  return make_numeric(DType::kInt64, v, std::move(shape));
}
NpyArray NpyArray::from_int32s(const std::vector<int32_t>& v, std::vector<int64_t> shape) {
  return make_numeric(DType::kInt32, v, std::move(shape));
}
NpyArray NpyArray::scalar_double(double v) { return make_numeric(DType::kFloat64, std::vector<double>{v}, {}); }

NpyArray NpyArray::from_strings(const std::vector<std::string>& v, std::vector<int64_t> shape) {
  std::vector<std::vector<uint32_t>> cps;
  size_t width = 1;
  for (const auto& s : v) {  // UTF-8 -> code points
    std::vector<uint32_t> cp;
    for (size_t i = 0; i < s.size();) {
      uint8_t c = uint8_t(s[i]);
      int n = c < 0x80 ? 1 : c < 0xe0 ? 2 : c < 0xf0 ? 3 : 4;
      uint32_t x = n == 1 ? c : n == 2 ? (c & 0x1f) : n == 3 ? (c & 0x0f) : (c & 0x07);
      for (int k = 1; k < n && i + k < s.size(); ++k) x = (x << 6) | (uint8_t(s[i + k]) & 0x3f);
      cp.push_back(x);
      i += n;
    }
    width = std::max(width, cp.size());
    cps.push_back(std::move(cp));
  }
  NpyArray a;
  a.dtype = DType::kUnicode;
  a.itemsize = 4 * width;
  a.shape = shape.size() == 1 && shape[0] == -1 ? std::vector<int64_t>{int64_t(v.size())} : std::move(shape);
  SF_THROW_IF(a.numel() != int64_t(v.size()), "string array of shape {} needs {} values, got {}", a.shape_str(),
              a.numel(), v.size());
  a.bytes.assign(v.size() * a.itemsize, 0);
  for (size_t i = 0; i < cps.size(); ++i)
    for (size_t k = 0; k < cps[i].size(); ++k) std::memcpy(&a.bytes[i * a.itemsize + 4 * k], &cps[i][k], 4);
  return a;
}

NpyArray NpyArray::scalar_string(const std::string& s) { return from_strings({s}, {}); }

namespace {
// What an .npy header says: the array without its bytes, and where its `need` bytes of data start.
struct NpyLayout {
  NpyArray a;
  size_t data_start = 0;
  uint64_t need = 0;
  bool big_endian = false;
  bool fortran = false;
};

// Parses the header of the .npy bytes [p, p + size) and checks that they hold the data it declares.
// With `check_data` false, [p, p + size) may end with the header (a stream checks the data's size itself).
NpyLayout parse_npy_header(const uint8_t* p, size_t size, const std::string& what, bool check_data = true) {
  const std::string b(reinterpret_cast<const char*>(p), std::min<size_t>(size, 12));  // magic, version, length
  SF_THROW_IF(size < 10 || b.compare(0, 6, "\x93NUMPY") != 0, "{}: not an .npy array (bad magic)", what);
  int major = uint8_t(b[6]);
  size_t hlen, hstart;
  if (major == 1) {
    hlen = rd16(b, 8);
    hstart = 10;
  } else {
    SF_THROW_IF(size < 12, "{}: truncated .npy header", what);
    hlen = rd32(b, 8);
    hstart = 12;
  }
  SF_THROW_IF(hstart + hlen > size, "{}: truncated .npy header ({} bytes, file has {})", what, hlen, size);
  const std::string h(reinterpret_cast<const char*>(p) + hstart, hlen);
  std::string descr = dict_value(h, "descr", what);
  std::string fortran = dict_value(h, "fortran_order", what);
  std::string shape_s = dict_value(h, "shape", what);

  NpyLayout l;
  NpyArray& a = l.a;
  for (size_t i = 0; i < shape_s.size();) {
    while (i < shape_s.size() && (shape_s[i] == ' ' || shape_s[i] == ',')) ++i;
    if (i >= shape_s.size()) break;
    size_t e = i;
    while (e < shape_s.size() && std::isdigit(uint8_t(shape_s[e]))) ++e;
    SF_THROW_IF(e == i || e - i > 15, "{}: bad shape '({})' in .npy header", what, shape_s);
    a.shape.push_back(std::stoll(shape_s.substr(i, e - i)));
    i = e;
  }
  SF_THROW_IF(descr.size() < 2, "{}: bad dtype '{}'", what, descr);
  char order = descr[0];
  l.big_endian = order == '>';
  std::string body = (order == '<' || order == '>' || order == '|' || order == '=') ? descr.substr(1) : descr;
  char kind = body[0];
  SF_THROW_IF(kind == 'O', "{}: object arrays (pickled Python objects) are not supported; store plain arrays", what);
  size_t n = 0;
  try {
    n = std::stoul(body.substr(1));
  } catch (...) {
    SF_THROW("{}: unsupported dtype '{}'", what, descr);
  }
  SF_THROW_IF(n == 0 || n > (1u << 20), "{}: unsupported dtype '{}' (item size {})", what, descr, n);
  if (kind == 'U') {
    a.dtype = DType::kUnicode;
    a.itemsize = 4 * n;
  } else if (kind == 'S' || kind == 'a') {
    a.dtype = DType::kBytes;
    a.itemsize = n;
  } else {
    bool found = false;
    for (const auto& i : kNumeric)
      if (i.kind == kind && i.size == n) {
        a.dtype = i.dtype;
        a.itemsize = n;
        found = true;
      }
    SF_THROW_IF(!found, "{}: unsupported dtype '{}'", what, descr);
  }
  l.data_start = hstart + hlen;
  // The element count and byte size, refused on overflow: a header may claim any shape.
  uint64_t need = a.itemsize;
  for (int64_t d : a.shape)
    SF_THROW_IF(__builtin_mul_overflow(need, uint64_t(d), &need) || need > (uint64_t(1) << 62),
                "{}: shape {} of dtype {} is too large", what, a.shape_str(), descr);
  SF_THROW_IF(check_data && size - l.data_start < need, "{}: truncated data: shape {} dtype {} needs {} bytes, file has {}", what,
              a.shape_str(), descr, need, size - l.data_start);
  l.need = need;
  l.fortran = fortran.find("True") != std::string::npos;
  a.source = what;
  return l;
}

// The array of `l` once its bytes are in l.a.bytes: little endian, C order.
NpyArray finish_npy(NpyLayout& l) {
  NpyArray& a = l.a;
  if (l.big_endian) swap_bytes(a.bytes, a.dtype == DType::kUnicode ? 4 : a.dtype == DType::kBytes ? 1 : a.itemsize);
  if (l.fortran && a.shape.size() > 1) a.bytes = fortran_to_c(a.bytes, a.shape, a.itemsize);
  return std::move(a);
}

// parse_npy of bytes the caller gives up: the data are moved to the front of `b`, which becomes the array's
// bytes (no second buffer).
NpyArray parse_npy_buffer(std::vector<uint8_t>&& b, const std::string& what) {
  NpyLayout l = parse_npy_header(b.data(), b.size(), what);
  if (l.need > 0 && l.data_start > 0) std::memmove(b.data(), b.data() + l.data_start, static_cast<size_t>(l.need));
  b.resize(static_cast<size_t>(l.need));
  l.a.bytes = std::move(b);
  return finish_npy(l);
}

// The .npy header (magic, version, length, the dict padded to 64 bytes) serialize_npy writes before the data.
std::string npy_header(DType dtype, size_t itemsize, const std::vector<int64_t>& shape_v) {
  std::string shape = "(";
  for (size_t i = 0; i < shape_v.size(); ++i) shape += std::to_string(shape_v[i]) + ", ";
  if (shape_v.size() > 1) shape.resize(shape.size() - 2);
  else if (shape_v.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  std::string h = "{'descr': '" + descr_of(dtype, itemsize) + "', 'fortran_order': False, 'shape': " + shape + ", }";
  size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  wr16(out, uint16_t(h.size()));
  return out + h;
}
}  // namespace

NpyArray parse_npy(const std::string& b, const std::string& what) {
  NpyLayout l = parse_npy_header(reinterpret_cast<const uint8_t*>(b.data()), b.size(), what);
  l.a.bytes.assign(b.begin() + l.data_start, b.begin() + l.data_start + l.need);
  return finish_npy(l);
}

std::string serialize_npy(const NpyArray& a) {
  SF_CHECK(int64_t(a.bytes.size()) == a.numel() * int64_t(a.itemsize));
  std::string out = npy_header(a.dtype, a.itemsize, a.shape);
  out.append(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  return out;
}

NpyArray read_npy(const std::string& path) { return parse_npy(read_file(path), path); }
void write_npy(const std::string& path, const NpyArray& a) { write_file_atomic(path, serialize_npy(a)); }

namespace {
// Calls fn(member name, "<path>:<name>", member bytes) for each member of the zip file `path`, in directory
// order, after checking its CRC-32. Only the end records, the central directory and one member at a time are
// read; with `keep` false the members are checked in chunks and fn gets an empty buffer (verify_zip_file).
// Errors name `path` (and the member).
struct ZipEntry {
  std::string name, what;  // the member's name, and "<path>:<name>" for errors
  uint16_t method = 0;
  uint32_t crc = 0;
  uint64_t csize = 0, usize = 0, data = 0;  // compressed and uncompressed sizes, offset of the data in the file
};

// The members of the zip file `f` (`path`) in directory order, from the end records, the central directory and
// each member's local header; every offset and size is checked against the file's size.
std::vector<ZipEntry> read_zip_directory(const ZipFileReader& f, const std::string& path) {
  const uint64_t size = f.size();
  SF_THROW_IF(size < 22, "{}: not an npz file (too short, {} bytes)", path, size);
  // End of central directory: last 22..(22+65535) bytes.
  FileBytes tail;
  tail.file_size = size;
  tail.base = size > 22 + 65535 ? size - 22 - 65535 : 0;
  tail.data = f.read(tail.base, size - tail.base);
  uint64_t eocd = UINT64_MAX;
  for (uint64_t i = size - 22 + 1; i-- > tail.base;)
    if (tail.u32(i) == 0x06054b50) { eocd = i; break; }
  SF_THROW_IF(eocd == UINT64_MAX, "{}: not an npz/zip file or truncated (no end-of-directory record)", path);
  uint64_t entries = tail.u16(eocd + 10);
  uint64_t cd_off = tail.u32(eocd + 16);
  if ((entries == 0xffff || cd_off == 0xffffffffu) && eocd >= 20) {
    const FileBytes locator{f.read(eocd - 20, 20), eocd - 20, size};
    if (locator.u32(eocd - 20) == 0x07064b50) {
      uint64_t e64 = locator.u64(eocd - 20 + 8);
      SF_THROW_IF(!inside(size, e64, 56), "{}: corrupt zip64 directory", path);
      const FileBytes rec{f.read(e64, 56), e64, size};
      SF_THROW_IF(rec.u32(e64) != 0x06064b50, "{}: corrupt zip64 directory", path);
      entries = rec.u64(e64 + 32);
      cd_off = rec.u64(e64 + 48);
    }
  }
  // The directory runs from cd_off towards the end records: everything from there to the end of the file is
  // read (a few kB for a well-formed file).
  const FileBytes cd{cd_off < size ? f.read(cd_off, size - cd_off) : std::string(), std::min(cd_off, size), size};
  std::vector<ZipEntry> out;
  uint64_t p = cd_off;
  for (uint64_t e = 0; e < entries; ++e) {
    SF_THROW_IF(!cd.has(p, 46) || cd.u32(p) != 0x02014b50, "{}: corrupt zip central directory (entry {})", path, e);
    ZipEntry z;
    z.method = cd.u16(p + 10);
    z.crc = cd.u32(p + 16);
    z.csize = cd.u32(p + 20);
    z.usize = cd.u32(p + 24);
    uint16_t nlen = cd.u16(p + 28), xlen = cd.u16(p + 30), clen = cd.u16(p + 32);
    uint64_t loff = cd.u32(p + 42);
    SF_THROW_IF(!cd.has(p + 46, uint64_t(nlen) + xlen), "{}: truncated zip directory", path);
    z.name = cd.data.substr(size_t(p + 46 - cd.base), nlen);
    for (uint64_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + xlen;) {  // zip64 extra field
      uint16_t id = cd.u16(x), sz = cd.u16(x + 2);
      if (id == 0x0001) {
        uint64_t q = x + 4;
        if (z.usize == 0xffffffffu) { z.usize = cd.u64(q); q += 8; }
        if (z.csize == 0xffffffffu) { z.csize = cd.u64(q); q += 8; }
        if (loff == 0xffffffffu) { loff = cd.u64(q); q += 8; }
      }
      x += 4 + sz;
    }
    p += 46 + nlen + xlen + clen;
    z.what = path + ":" + z.name;
    SF_THROW_IF(!inside(size, loff, 30), "{}: corrupt local header", z.what);
    const FileBytes local{f.read(loff, 30), loff, size};
    SF_THROW_IF(local.u32(loff) != 0x04034b50, "{}: corrupt local header", z.what);
    z.data = loff + 30 + local.u16(loff + 26) + local.u16(loff + 28);
    SF_THROW_IF(!inside(size, z.data, z.csize), "{}: truncated member ({} bytes needed, file ends)", z.what, z.csize);
    out.push_back(std::move(z));
  }
  return out;
}

// The npz key of a member name (without ".npy").
std::string npz_key(const std::string& name) {
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0 ? name.substr(0, name.size() - 4) : name;
}

// Calls fn(member name, "<path>:<name>", member bytes) for each member of the zip file `path`, in directory
// order, after checking its CRC-32. Only the end records, the central directory and one member at a time are
// read; with `keep` false the members are checked in chunks and fn gets an empty buffer (verify_zip_file).
// Members whose key is in `skip` are neither read nor checked. Errors name `path` (and the member).
template <class Fn>
void for_each_zip_member(const std::string& path, bool keep, Fn&& fn, const std::vector<std::string>& skip = {}) {
  const ZipFileReader f(path);
  for (const ZipEntry& z : read_zip_directory(f, path)) {
    if (std::find(skip.begin(), skip.end(), npz_key(z.name)) != skip.end()) continue;
    const std::string& what = z.what;
    const uint16_t method = z.method;
    const uint32_t crc = z.crc;
    const uint64_t csize = z.csize, usize = z.usize, data = z.data;
    std::vector<uint8_t> raw;
    uint32_t got = 0;
    if (method == 0) {
      if (keep) {
        raw.resize(static_cast<size_t>(csize));
        f.read_into(data, csize, raw.data());
        got = crc32_of(static_cast<uint32_t>(crc32(0L, Z_NULL, 0)), raw.data(), raw.size());
      } else {
        std::vector<uint8_t> chunk(static_cast<size_t>(std::min<uint64_t>(csize, kChunk)));
        got = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
        for (uint64_t o = 0; o < csize; o += chunk.size()) {
          const uint64_t n = std::min<uint64_t>(chunk.size(), csize - o);
          f.read_into(data + o, n, chunk.data());
          got = crc32_of(got, chunk.data(), n);
        }
      }
    } else if (method == 8) {
      // The size check comes first (inflate_member): a claim beyond deflate's ratio allocates nothing.
      if (keep && usize <= 1032 * uint64_t(csize) + 1024 && usize < 0xffffffffu) raw.resize(static_cast<size_t>(usize));
      got = inflate_member(f, data, csize, usize, keep ? raw.data() : nullptr, what);
    } else {
      SF_THROW("{}: unsupported zip compression method {}", what, method);
    }
    SF_THROW_IF(got != crc, "{}: CRC mismatch (corrupt file)", what);
    fn(z.name, what, raw);
  }
}

Npz parse_npz(const std::string& path, const std::vector<std::string>& skip) {
  Npz out;
  for_each_zip_member(path, true, [&](const std::string& name, const std::string& what, std::vector<uint8_t>& raw) {
    const std::string key = npz_key(name);
    // Pickled members (e.g. the joint-name dictionaries inside official SMPL-X files) are code, not data:
    // they are skipped, so the plain arrays beside them stay readable. Asking for one later reports it missing.
    if (is_object_array(raw.data(), raw.size())) {
      log_debug(fmt::format("{}: skipping pickled object array", what));
      return;
    }
    out[key] = parse_npy_buffer(std::move(raw), what);
  }, skip);
  return out;
}
}  // namespace

void verify_zip_file(const std::string& path) {
  try {
    for_each_zip_member(path, false, [](const std::string&, const std::string&, std::vector<uint8_t>&) {});
  } catch (const Error& e) {
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

std::vector<std::string> npz_keys(const std::string& path) {
  try {
    const ZipFileReader f(path);
    std::vector<std::string> keys;
    for (const ZipEntry& z : read_zip_directory(f, path)) keys.push_back(npz_key(z.name));
    return keys;
  } catch (const Error& e) {
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

Npz read_npz(const std::string& path, const std::vector<std::string>& skip) {
  try {
    return parse_npz(path, skip);
  } catch (const Error& e) {
    // The field readers' bounds errors do not know the file.
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

NpzWriter::NpzWriter(const std::string& path, bool compress) : path_(path), compress_(compress) {}

NpzWriter::Member& NpzWriter::new_member(const std::string& key, DType dtype, size_t itemsize,
                                         std::vector<int64_t> shape) {
  SF_CHECK(!committed_);
  for (const auto& i : kNumeric) SF_CHECK(i.dtype != dtype || i.size == itemsize);
  SF_CHECK(itemsize > 0 && (dtype != DType::kUnicode || itemsize % 4 == 0));
  for (int64_t d : shape) SF_CHECK(d >= 0);
  auto [it, added] = members_.try_emplace(key);
  SF_THROW_IF(!added, "{}: npz member '{}' given twice", path_, key);
  Member& m = it->second;
  m.array.dtype = dtype;
  m.array.itemsize = itemsize;
  m.array.shape = std::move(shape);
  return m;
}

void NpzWriter::add(const std::string& key, NpyArray a) {
  SF_CHECK(int64_t(a.bytes.size()) == a.numel() * int64_t(a.itemsize));
  Member& m = new_member(key, a.dtype, a.itemsize, a.shape);
  m.array.bytes = std::move(a.bytes);
  m.data = m.array.bytes.data();  // the map's node does not move
}

void NpzWriter::add_view(const std::string& key, DType dtype, size_t itemsize, std::vector<int64_t> shape,
                         const void* data) {
  Member& m = new_member(key, dtype, itemsize, std::move(shape));
  SF_CHECK(data || m.array.numel() == 0);
  m.data = static_cast<const uint8_t*>(data);
}

void NpzWriter::add_vector(const std::string& key, DType dtype, size_t itemsize, size_t values,
                           std::vector<int64_t> shape, const void* data) {
  NpyArray shaped;
  shaped.shape = shape;
  SF_THROW_IF(shaped.numel() != int64_t(values), "{}: '{}' of shape {} needs {} values, got {}", path_, key,
              shaped.shape_str(), shaped.numel(), values);
  new_member(key, dtype, itemsize, std::move(shape)).data = static_cast<const uint8_t*>(data);
}
void NpzWriter::add_view(const std::string& key, const std::vector<float>& v, std::vector<int64_t> shape) {
  add_vector(key, DType::kFloat32, 4, v.size(), std::move(shape), v.data());
}
void NpzWriter::add_view(const std::string& key, const std::vector<double>& v, std::vector<int64_t> shape) {
  add_vector(key, DType::kFloat64, 8, v.size(), std::move(shape), v.data());
}
void NpzWriter::add_view(const std::string& key, const std::vector<int32_t>& v, std::vector<int64_t> shape) {
  add_vector(key, DType::kInt32, 4, v.size(), std::move(shape), v.data());
}
void NpzWriter::add_view(const std::string& key, const std::vector<int64_t>& v, std::vector<int64_t> shape) {
  add_vector(key, DType::kInt64, 8, v.size(), std::move(shape), v.data());
}

void NpzWriter::add_rows(const std::string& key, DType dtype, size_t itemsize, std::vector<int64_t> shape,
                         FillRows fill) {
  SF_CHECK(fill);
  new_member(key, dtype, itemsize, std::move(shape)).fill = std::move(fill);
}

void NpzWriter::commit() {
  SF_CHECK(!committed_);
  committed_ = true;
  SF_THROW_IF(members_.size() > 0xffff, "{}: {} members, more than the npz writer's 65,535", path_, members_.size());
  AtomicFileWriter file(path_);
  std::string cd;
  std::vector<uint8_t> rows;  // a fill function's chunk
  for (const auto& [key, m] : members_) {
    const NpyArray& a = m.array;
    const std::string header = npy_header(a.dtype, a.itemsize, a.shape);
    const uint64_t nbytes = uint64_t(a.numel()) * a.itemsize;
    const uint64_t usize = header.size() + nbytes;
    const uint64_t off = file.size();
    SF_THROW_IF(usize >= 0xffffffffu || off >= 0xffffffffu, "{}: member '{}' too large for npz writer", path_, key);
    const uint16_t method = compress_ ? 8 : 0;
    const std::string name = key + ".npy";
    // Local header; fixed timestamp 1980-01-01 00:00 for byte-identical output. The CRC and the compressed
    // size are written once the data are (below).
    std::string local;
    wr32(local, 0x04034b50); wr16(local, 20); wr16(local, 0); wr16(local, method); wr16(local, 0); wr16(local, 0x21);
    wr32(local, 0); wr32(local, 0); wr32(local, uint32_t(usize));
    wr16(local, uint16_t(name.size())); wr16(local, 0);
    local += name;
    file.write(local.data(), local.size());

    MemberWriter body(file, compress_);
    body.put(header);
    if (m.data) {
      body.put(m.data, nbytes);
    } else if (nbytes > 0) {
      const int64_t n_rows = a.shape.empty() ? 1 : a.shape[0];
      const uint64_t row_bytes = nbytes / uint64_t(n_rows);
      const int64_t per_chunk = int64_t(std::max<uint64_t>(1, kChunk / row_bytes));
      rows.resize(static_cast<size_t>(std::min<int64_t>(per_chunk, n_rows) * row_bytes));
      for (int64_t r = 0; r < n_rows; r += per_chunk) {
        const int64_t n = std::min(per_chunk, n_rows - r);
        m.fill(r, n, rows.data());
        body.put(rows.data(), uint64_t(n) * row_bytes);
      }
    }
    body.finish();
    SF_THROW_IF(body.written() >= 0xffffffffu || file.size() >= 0xffffffffu, "{}: member '{}' too large for npz writer",
                path_, key);
    const uint32_t crc = body.crc(), csize = uint32_t(body.written());
    std::string sizes;
    wr32(sizes, crc); wr32(sizes, csize); wr32(sizes, uint32_t(usize));
    file.write_at(off + 14, sizes.data(), sizes.size());

    wr32(cd, 0x02014b50); wr16(cd, 20); wr16(cd, 20); wr16(cd, 0); wr16(cd, method); wr16(cd, 0); wr16(cd, 0x21);
    wr32(cd, crc); wr32(cd, csize); wr32(cd, uint32_t(usize));
    wr16(cd, uint16_t(name.size())); wr16(cd, 0); wr16(cd, 0); wr16(cd, 0); wr16(cd, 0); wr32(cd, 0);
    wr32(cd, uint32_t(off));
    cd += name;
  }
  const uint64_t cd_off = file.size();
  SF_THROW_IF(cd_off + cd.size() >= 0xffffffffu, "{}: too large for npz writer ({} bytes)", path_, cd_off + cd.size());
  const uint16_t count = uint16_t(members_.size());
  std::string end = cd;
  wr32(end, 0x06054b50); wr16(end, 0); wr16(end, 0); wr16(end, count); wr16(end, count);
  wr32(end, uint32_t(cd.size())); wr32(end, uint32_t(cd_off)); wr16(end, 0);
  file.write(end.data(), end.size());
  file.commit();
}

void write_npz(const std::string& path, const Npz& arrays, bool compress) {
  NpzWriter w(path, compress);
  for (const auto& [key, a] : arrays) {
    SF_CHECK(int64_t(a.bytes.size()) == a.numel() * int64_t(a.itemsize));
    w.add_view(key, a.dtype, a.itemsize, a.shape, a.bytes.data());
  }
  w.commit();
}

const NpyArray& npz_get(const Npz& npz, const std::string& key, const std::string& file, const std::string& expected) {
  auto it = npz.find(key);
  if (it == npz.end()) {
    std::string have;
    for (const auto& kv : npz) have += (have.empty() ? "" : ", ") + kv.first;
    SF_THROW("{}: missing array '{}'{}{} (file has: {})", file, key, expected.empty() ? "" : ", expected ", expected,
             have);
  }
  return it->second;
}



// ---- NpzArrayStream ----------------------------------------------------------------------------------------

struct NpzArrayStream::Impl {
  ZipFileReader file;
  ZipEntry entry;
  NpyLayout layout;
  z_stream zs{};
  bool inflating = false;
  std::vector<uint8_t> in;       // deflated input, read kStreamChunk bytes at a time
  uint64_t consumed = 0;         // compressed bytes read from the file (stored: member bytes read)
  uint64_t produced = 0;         // member bytes handed out (the .npy header included)
  uint32_t crc = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
  int64_t position = 0;          // elements consumed
  bool finished = false;
  NpyArray scratch;              // raw elements of one piece, converted by copy_to
  static constexpr size_t kStreamChunk = size_t(1) << 16;

  Impl(const std::string& path) : file(path) {}
  ~Impl() {
    if (inflating) inflateEnd(&zs);
  }

  // The next n bytes of the member (the data as it is in the file, or inflated).
  void pull(uint8_t* dst, uint64_t n) {
    SF_THROW_IF(n > entry.usize - produced, "{}: truncated member: {} more bytes wanted at byte {} of {}", entry.what,
                n, produced, entry.usize);
    if (entry.method == 0) {
      file.read_into(entry.data + consumed, n, dst);
      consumed += n;
    } else {
      uint64_t got = 0;
      while (got < n) {
        if (zs.avail_in == 0 && consumed < entry.csize) {
          const uint64_t k = std::min<uint64_t>(in.size(), entry.csize - consumed);
          file.read_into(entry.data + consumed, k, in.data());
          zs.next_in = in.data();
          zs.avail_in = static_cast<uInt>(k);
          consumed += k;
        }
        zs.next_out = dst + got;
        zs.avail_out = static_cast<uInt>(std::min<uint64_t>(n - got, uint64_t(1) << 30));
        const int rc = inflate(&zs, Z_NO_FLUSH);
        const uint64_t step = static_cast<uint64_t>(zs.next_out - (dst + got));
        got += step;
        // The stream's end before the bytes the header promised, no progress, or corrupt data.
        SF_THROW_IF((rc == Z_STREAM_END && got < n) || (rc != Z_OK && rc != Z_STREAM_END) || (step == 0 && rc == Z_OK &&
                    zs.avail_in == 0 && consumed >= entry.csize),
                    "{}: corrupt deflate data (zlib {}, {} of {} bytes)", entry.what, rc, produced + got, entry.usize);
      }
    }
    crc = crc32_of(crc, dst, n);
    produced += n;
  }

  bool fortran() const { return layout.fortran && layout.a.shape.size() > 1; }

  // `count` elements into scratch.bytes, in little-endian order.
  void pull_elements(int64_t count) {
    SF_THROW_IF(finished, "{}: read after finish()", entry.what);
    SF_THROW_IF(fortran(), "{}: Fortran-order arrays cannot be read as a stream (read the file whole)", entry.what);
    SF_THROW_IF(count < 0 || count > layout.a.numel() - position, "{}: elements [{}, {}) asked of {}", entry.what,
                position, position + count, layout.a.numel());
    scratch.shape = {count};
    scratch.bytes.resize(static_cast<size_t>(count) * scratch.itemsize);
    pull(scratch.bytes.data(), scratch.bytes.size());
    if (layout.big_endian) swap_bytes(scratch.bytes, scratch.itemsize);
    position += count;
  }
};

NpzArrayStream::NpzArrayStream(const std::string& path, const std::string& key) {
  try {
    impl_ = std::make_unique<Impl>(path);
    Impl& s = *impl_;
    bool found = false;
    for (ZipEntry& z : read_zip_directory(s.file, path))
      if (npz_key(z.name) == key) {
        s.entry = std::move(z);
        found = true;
        break;
      }
    SF_THROW_IF(!found, "{}: missing array '{}'", path, key);
    ZipEntry& z = s.entry;
    SF_THROW_IF(z.method != 0 && z.method != 8, "{}: unsupported zip compression method {}", z.what, z.method);
    if (z.method == 0) {
      SF_THROW_IF(z.usize != z.csize, "{}: corrupt zip member: stored with {} bytes but {} claimed", z.what, z.csize,
                  z.usize);
    } else {
      SF_THROW_IF(z.usize > 1032 * uint64_t(z.csize) + 1024, "{}: corrupt zip member: {} compressed bytes cannot "
                  "inflate to the {} bytes its header claims", z.what, z.csize, z.usize);
      SF_THROW_IF(inflateInit2(&s.zs, -MAX_WBITS) != Z_OK, "{}: zlib init failed", z.what);
      s.inflating = true;
      s.in.resize(static_cast<size_t>(std::min<uint64_t>(std::max<uint64_t>(z.csize, 1), Impl::kStreamChunk)));
    }
    // The .npy header: magic, version and length, then the dictionary.
    std::vector<uint8_t> head(12);
    const uint64_t fixed = std::min<uint64_t>(12, z.usize);
    s.pull(head.data(), fixed);
    SF_THROW_IF(fixed < 10 || std::memcmp(head.data(), "\x93NUMPY", 6) != 0, "{}: not an .npy array (bad magic)", z.what);
    const uint64_t hstart = head[6] == 1 ? 10 : 12;
    const uint64_t hlen = head[6] == 1 ? uint64_t(head[8]) | uint64_t(head[9]) << 8
                                       : uint64_t(head[8]) | uint64_t(head[9]) << 8 | uint64_t(head[10]) << 16 |
                                             uint64_t(head[11]) << 24;
    SF_THROW_IF(hlen > (uint64_t(1) << 20) || hstart + hlen > z.usize || hstart + hlen < fixed, "{}: truncated .npy header ({} bytes, member "
                "has {})", z.what, hlen, z.usize);
    head.resize(static_cast<size_t>(hstart + hlen));
    s.pull(head.data() + fixed, hstart + hlen - fixed);
    if (is_object_array(head.data(), head.size()))
      SF_THROW("{}: object arrays (pickled Python objects) are not supported; store plain arrays", z.what);
    s.layout = parse_npy_header(head.data(), head.size(), z.what, false);
    SF_THROW_IF(z.usize - s.produced < s.layout.need, "{}: truncated data: shape {} needs {} bytes, member has {}",
                z.what, s.layout.a.shape_str(), s.layout.need, z.usize - s.produced);
    s.scratch.dtype = s.layout.a.dtype;
    s.scratch.itemsize = s.layout.a.itemsize;
    s.scratch.source = z.what;
  } catch (const Error& e) {
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

NpzArrayStream::~NpzArrayStream() = default;

const NpyArray& NpzArrayStream::header() const { return impl_->layout.a; }
int64_t NpzArrayStream::position() const { return impl_->position; }
bool NpzArrayStream::fortran_order() const { return impl_->fortran(); }

void NpzArrayStream::skip(int64_t count) {
  const int64_t piece = static_cast<int64_t>(Impl::kStreamChunk / impl_->scratch.itemsize) + 1;
  for (int64_t done = 0; done < count;) {
    const int64_t n = std::min(piece, count - done);
    impl_->pull_elements(n);
    done += n;
  }
}

template <class T>
void NpzArrayStream::read_as(T* out, int64_t count) {
  SF_THROW_IF(!impl_->scratch.is_numeric(), "{}: string array read as numbers", impl_->entry.what);
  const int64_t piece = static_cast<int64_t>(Impl::kStreamChunk / impl_->scratch.itemsize) + 1;
  for (int64_t done = 0; done < count;) {
    const int64_t n = std::min(piece, count - done);
    impl_->pull_elements(n);
    impl_->scratch.copy_to(out + done, 0, n);
    done += n;
  }
}

void NpzArrayStream::read(double* out, int64_t count) { read_as(out, count); }
void NpzArrayStream::read(float* out, int64_t count) { read_as(out, count); }
void NpzArrayStream::read(int64_t* out, int64_t count) { read_as(out, count); }

void NpzArrayStream::finish() {
  Impl& s = *impl_;
  if (s.finished) return;
  std::vector<uint8_t> rest(Impl::kStreamChunk);
  while (s.produced < s.entry.usize) {
    const uint64_t n = std::min<uint64_t>(rest.size(), s.entry.usize - s.produced);
    s.pull(rest.data(), n);
  }
  if (s.entry.method == 8) {  // the deflate stream must end exactly here
    uint8_t extra = 0;
    int rc = Z_OK;
    for (;;) {
      if (s.zs.avail_in == 0 && s.consumed < s.entry.csize) {
        const uint64_t k = std::min<uint64_t>(s.in.size(), s.entry.csize - s.consumed);
        s.file.read_into(s.entry.data + s.consumed, k, s.in.data());
        s.zs.next_in = s.in.data();
        s.zs.avail_in = static_cast<uInt>(k);
        s.consumed += k;
      }
      s.zs.next_out = &extra;
      s.zs.avail_out = 1;
      rc = inflate(&s.zs, Z_NO_FLUSH);
      if (rc != Z_OK || s.zs.avail_out == 0) break;
    }
    SF_THROW_IF(rc != Z_STREAM_END || s.zs.avail_out == 0, "{}: corrupt deflate data (zlib {}, more than the {} bytes "
                "its header claims, or no end)", s.entry.what, rc, s.entry.usize);
  }
  SF_THROW_IF(s.crc != s.entry.crc, "{}: CRC mismatch (corrupt file)", s.entry.what);
  s.finished = true;
}

}  // namespace skelformer
