#include "skelformer/core/npy.h"

#include <zlib.h>

#include <algorithm>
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
// True when [o, o + n) lies inside s (no overflow for any o, n).
bool inside(const std::string& s, uint64_t o, uint64_t n) { return o <= s.size() && n <= s.size() - o; }
uint16_t rd16(const std::string& s, size_t o) {
  need_bytes(s, o, 2);
  return uint16_t(uint8_t(s[o]) | (uint8_t(s[o + 1]) << 8));
}
uint32_t rd32(const std::string& s, size_t o) { return uint32_t(rd16(s, o)) | (uint32_t(rd16(s, o + 2)) << 16); }
uint64_t rd64(const std::string& s, size_t o) { return uint64_t(rd32(s, o)) | (uint64_t(rd32(s, o + 4)) << 32); }
void wr16(std::string& s, uint16_t v) { s.push_back(char(v & 0xff)); s.push_back(char(v >> 8)); }
void wr32(std::string& s, uint32_t v) { wr16(s, uint16_t(v & 0xffff)); wr16(s, uint16_t(v >> 16)); }

std::string inflate_raw(const std::string& in, size_t offset, size_t csize, size_t usize, const std::string& what) {
  // Deflate expands at most ~1032:1, so a larger claim is a corrupt (or hostile) header, refused before the
  // output buffer is allocated; zlib's counters are 32-bit.
  SF_THROW_IF(usize > 1032 * uint64_t(csize) + 1024 || usize >= 0xffffffffu || csize >= 0xffffffffu,
              "{}: corrupt zip member: {} compressed bytes cannot inflate to the {} bytes its header claims", what,
              csize, usize);
  std::string out(usize, '\0');
  z_stream zs{};
  SF_THROW_IF(inflateInit2(&zs, -MAX_WBITS) != Z_OK, "{}: zlib init failed", what);
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + offset));
  zs.avail_in = static_cast<uInt>(csize);
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(usize);
  int rc = inflate(&zs, Z_FINISH);
  size_t produced = zs.total_out;
  inflateEnd(&zs);
  SF_THROW_IF(rc != Z_STREAM_END || produced != usize, "{}: corrupt deflate data (zlib {}, {} of {} bytes)", what,
              rc, produced, usize);
  return out;
}

// Z_BEST_SPEED: on float arrays (a 4,097-frame solve result, 8 MB) level 1 writes 5 % more bytes than zlib's
// default level 6 in a quarter of the time (0.24 against 0.98 s), and the writing was a fifth of `solve`.
std::string deflate_raw(const std::string& in) {
  z_stream zs{};
  SF_CHECK(deflateInit2(&zs, Z_BEST_SPEED, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  std::string out(deflateBound(&zs, in.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  int rc = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  SF_CHECK(rc == Z_STREAM_END);
  return out;
}

// True when .npy bytes declare an object dtype ('|O').
bool is_object_array(const std::string& b) {
  if (b.size() < 12 || b.compare(0, 6, "\x93NUMPY") != 0) return false;
  size_t hlen = uint8_t(b[6]) == 1 ? rd16(b, 8) : rd32(b, 8);
  size_t hstart = uint8_t(b[6]) == 1 ? 10 : 12;
  std::string h = b.substr(hstart, std::min(hlen, b.size() - hstart));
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

NpyArray parse_npy(const std::string& b, const std::string& what) {
  SF_THROW_IF(b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0, "{}: not an .npy array (bad magic)", what);
  int major = uint8_t(b[6]);
  size_t hlen, hstart;
  if (major == 1) {
    hlen = rd16(b, 8);
    hstart = 10;
  } else {
    SF_THROW_IF(b.size() < 12, "{}: truncated .npy header", what);
    hlen = rd32(b, 8);
    hstart = 12;
  }
  SF_THROW_IF(hstart + hlen > b.size(), "{}: truncated .npy header ({} bytes, file has {})", what, hlen, b.size());
  std::string h = b.substr(hstart, hlen);
  std::string descr = dict_value(h, "descr", what);
  std::string fortran = dict_value(h, "fortran_order", what);
  std::string shape_s = dict_value(h, "shape", what);

  NpyArray a;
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
  bool big = order == '>';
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
  size_t data_start = hstart + hlen;
  // The element count and byte size, refused on overflow: a header may claim any shape.
  uint64_t need = a.itemsize;
  for (int64_t d : a.shape)
    SF_THROW_IF(__builtin_mul_overflow(need, uint64_t(d), &need) || need > (uint64_t(1) << 62),
                "{}: shape {} of dtype {} is too large", what, a.shape_str(), descr);
  SF_THROW_IF(b.size() - data_start < need, "{}: truncated data: shape {} dtype {} needs {} bytes, file has {}", what,
              a.shape_str(), descr, need, b.size() - data_start);
  a.bytes.assign(b.begin() + data_start, b.begin() + data_start + need);
  a.source = what;
  if (big) swap_bytes(a.bytes, a.dtype == DType::kUnicode ? 4 : a.dtype == DType::kBytes ? 1 : a.itemsize);
  if (fortran.find("True") != std::string::npos && a.shape.size() > 1)
    a.bytes = fortran_to_c(a.bytes, a.shape, a.itemsize);
  return a;
}

std::string serialize_npy(const NpyArray& a) {
  SF_CHECK(int64_t(a.bytes.size()) == a.numel() * int64_t(a.itemsize));
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ", ";
  if (a.shape.size() > 1) shape.resize(shape.size() - 2);
  else if (a.shape.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  std::string h = "{'descr': '" + descr_of(a.dtype, a.itemsize) + "', 'fortran_order': False, 'shape': " + shape + ", }";
  size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  wr16(out, uint16_t(h.size()));
  out += h;
  out.append(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  return out;
}

NpyArray read_npy(const std::string& path) { return parse_npy(read_file(path), path); }
void write_npy(const std::string& path, const NpyArray& a) { write_file_atomic(path, serialize_npy(a)); }

namespace {
// Calls fn(member name, member bytes) for each member of the zip bytes `z`, in directory order, after checking
// its CRC-32. Errors name `path` (and the member).
template <class Fn>
void for_each_zip_member(const std::string& z, const std::string& path, Fn&& fn) {
  SF_THROW_IF(z.size() < 22, "{}: not an npz file (too short, {} bytes)", path, z.size());
  // End of central directory: last 22..(22+65535) bytes.
  size_t eocd = std::string::npos;
  size_t lo = z.size() > 22 + 65535 ? z.size() - 22 - 65535 : 0;
  for (size_t i = z.size() - 22 + 1; i-- > lo;)
    if (rd32(z, i) == 0x06054b50) { eocd = i; break; }
  SF_THROW_IF(eocd == std::string::npos, "{}: not an npz/zip file or truncated (no end-of-directory record)", path);
  uint64_t entries = rd16(z, eocd + 10);
  uint64_t cd_off = rd32(z, eocd + 16);
  if ((entries == 0xffff || cd_off == 0xffffffffu) && eocd >= 20 && rd32(z, eocd - 20) == 0x07064b50) {
    uint64_t e64 = rd64(z, eocd - 20 + 8);
    SF_THROW_IF(!inside(z, e64, 56) || rd32(z, e64) != 0x06064b50, "{}: corrupt zip64 directory", path);
    entries = rd64(z, e64 + 32);
    cd_off = rd64(z, e64 + 48);
  }
  size_t p = cd_off;
  for (uint64_t e = 0; e < entries; ++e) {
    SF_THROW_IF(!inside(z, p, 46) || rd32(z, p) != 0x02014b50, "{}: corrupt zip central directory (entry {})", path, e);
    uint16_t method = rd16(z, p + 10);
    uint32_t crc = rd32(z, p + 16);
    uint64_t csize = rd32(z, p + 20), usize = rd32(z, p + 24);
    uint16_t nlen = rd16(z, p + 28), xlen = rd16(z, p + 30), clen = rd16(z, p + 32);
    uint64_t loff = rd32(z, p + 42);
    SF_THROW_IF(p + 46 + nlen + xlen > z.size(), "{}: truncated zip directory", path);
    std::string name = z.substr(p + 46, nlen);
    for (size_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + xlen;) {  // zip64 extra field
      uint16_t id = rd16(z, x), sz = rd16(z, x + 2);
      if (id == 0x0001) {
        size_t q = x + 4;
        if (usize == 0xffffffffu) { usize = rd64(z, q); q += 8; }
        if (csize == 0xffffffffu) { csize = rd64(z, q); q += 8; }
        if (loff == 0xffffffffu) { loff = rd64(z, q); q += 8; }
      }
      x += 4 + sz;
    }
    p += 46 + nlen + xlen + clen;
    std::string what = path + ":" + name;
    SF_THROW_IF(!inside(z, loff, 30) || rd32(z, loff) != 0x04034b50, "{}: corrupt local header", what);
    size_t data = loff + 30 + rd16(z, loff + 26) + rd16(z, loff + 28);
    SF_THROW_IF(!inside(z, data, csize), "{}: truncated member ({} bytes needed, file ends)", what, csize);
    std::string raw;
    if (method == 0) {
      raw = z.substr(data, csize);
    } else if (method == 8) {
      raw = inflate_raw(z, data, csize, usize, what);
    } else {
      SF_THROW("{}: unsupported zip compression method {}", what, method);
    }
    uint32_t got = crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size()));
    SF_THROW_IF(got != crc, "{}: CRC mismatch (corrupt file)", what);
    fn(name, what, raw);
  }
}

Npz parse_npz(const std::string& z, const std::string& path) {
  Npz out;
  for_each_zip_member(z, path, [&](const std::string& name, const std::string& what, const std::string& raw) {
    std::string key = name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0 ? name.substr(0, name.size() - 4)
                                                                                       : name;
    // Pickled members (e.g. the joint-name dictionaries inside official SMPL-X files) are code, not data:
    // they are skipped, so the plain arrays beside them stay readable. Asking for one later reports it missing.
    if (is_object_array(raw)) {
      log_debug(fmt::format("{}: skipping pickled object array", what));
      return;
    }
    out[key] = parse_npy(raw, what);
  });
  return out;
}
}  // namespace

void verify_zip_file(const std::string& path) {
  const std::string z = read_file(path);
  try {
    for_each_zip_member(z, path, [](const std::string&, const std::string&, const std::string&) {});
  } catch (const Error& e) {
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

Npz read_npz(const std::string& path) {
  const std::string z = read_file(path);
  try {
    return parse_npz(z, path);
  } catch (const Error& e) {
    // The field readers' bounds errors do not know the file.
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    SF_THROW("{}: {}", path, e.what());
  }
}

void write_npz(const std::string& path, const Npz& arrays, bool compress) {
  std::string zip, cd;
  uint16_t count = 0;
  for (const auto& [key, arr] : arrays) {
    std::string raw = serialize_npy(arr);
    std::string body = compress ? deflate_raw(raw) : raw;
    uint16_t method = compress ? 8 : 0;
    SF_THROW_IF(raw.size() >= 0xffffffffu || zip.size() >= 0xffffffffu, "{}: member '{}' too large for npz writer",
                path, key);
    uint32_t crc = crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size()));
    std::string name = key + ".npy";
    uint32_t off = uint32_t(zip.size());
    // Local header; fixed timestamp 1980-01-01 00:00 for byte-identical output.
    wr32(zip, 0x04034b50); wr16(zip, 20); wr16(zip, 0); wr16(zip, method); wr16(zip, 0); wr16(zip, 0x21);
    wr32(zip, crc); wr32(zip, uint32_t(body.size())); wr32(zip, uint32_t(raw.size()));
    wr16(zip, uint16_t(name.size())); wr16(zip, 0);
    zip += name;
    zip += body;
    wr32(cd, 0x02014b50); wr16(cd, 20); wr16(cd, 20); wr16(cd, 0); wr16(cd, method); wr16(cd, 0); wr16(cd, 0x21);
    wr32(cd, crc); wr32(cd, uint32_t(body.size())); wr32(cd, uint32_t(raw.size()));
    wr16(cd, uint16_t(name.size())); wr16(cd, 0); wr16(cd, 0); wr16(cd, 0); wr16(cd, 0); wr32(cd, 0); wr32(cd, off);
    cd += name;
    ++count;
  }
  uint32_t cd_off = uint32_t(zip.size());
  zip += cd;
  wr32(zip, 0x06054b50); wr16(zip, 0); wr16(zip, 0); wr16(zip, count); wr16(zip, count);
  wr32(zip, uint32_t(cd.size())); wr32(zip, cd_off); wr16(zip, 0);
  write_file_atomic(path, zip);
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

}  // namespace skelformer
