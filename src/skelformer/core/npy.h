// NumPy .npy and .npz files, the container of every file contract (docs/architecture.md).
//
// Reads: float16/32/64, int8..64, uint8..64, bool, fixed-width unicode ('<U') and byte strings ('S'), C or
// Fortran order (Fortran is converted to C order), either byte order (converted to little endian). npz members
// may be stored or deflate-compressed, with or without zip64 records (NumPy writes zip64 headers).
// Writes: C order, little endian, npz stored or deflated, deterministic bytes (fixed timestamps, sorted keys).
// Object arrays (pickles) are refused with an error: they are code, not data.
//
// Memory (docs/memory.md): read_npz reads a file member by member, each inflated straight into the buffer that
// becomes the array's bytes; write_npz and NpzWriter deflate each member from the caller's data into the file
// as they go. Neither holds the file, nor a second copy of an array, in memory.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace skelformer {

enum class DType { kBool, kInt8, kInt16, kInt32, kInt64, kUInt8, kUInt16, kUInt32, kUInt64,
                   kFloat16, kFloat32, kFloat64, kUnicode, kBytes };

/// Name as NumPy spells it, e.g. "float32", "<U8".
std::string dtype_name(DType dtype, size_t itemsize);

/// One array. `bytes` holds numel * itemsize bytes, C order, little endian. For kUnicode each element is
/// itemsize/4 UTF-32 code units, for kBytes itemsize bytes, both zero-padded.
struct NpyArray {
  DType dtype = DType::kFloat64;
  size_t itemsize = 8;
  std::vector<int64_t> shape;  // empty = scalar (one element)
  std::vector<uint8_t> bytes;
  std::string source;  // where it was read ("model.npz:kintree_table"; set by parse_npy), named in errors

  int64_t numel() const;
  bool is_numeric() const { return dtype != DType::kUnicode && dtype != DType::kBytes; }
  bool is_string() const { return !is_numeric(); }
  /// "[3, 4]".
  std::string shape_str() const;

  /// Numeric elements converted to double / int64 (throws Error for strings, and in to_ints for a float element
  /// that is not finite or lies outside int64's range).
  std::vector<double> to_doubles() const;
  std::vector<int64_t> to_ints() const;
  /// Numeric elements as float: the values of to_doubles() narrowed to float, without the double copy.
  std::vector<float> to_floats() const;
  /// Elements [first, first + count) (count -1: to the end) converted as to_doubles / to_floats / to_ints do,
  /// into out[0, count): a caller converts a large array in chunks, or straight into its own buffer.
  void copy_to(double* out, int64_t first = 0, int64_t count = -1) const;
  void copy_to(float* out, int64_t first = 0, int64_t count = -1) const;
  void copy_to(int64_t* out, int64_t first = 0, int64_t count = -1) const;
  /// String elements (kUnicode decoded to UTF-8; trailing NULs stripped). Throws for numeric arrays.
  std::vector<std::string> to_strings() const;

  static NpyArray from_floats(const std::vector<float>& v, std::vector<int64_t> shape);
  static NpyArray from_doubles(const std::vector<double>& v, std::vector<int64_t> shape);
  static NpyArray from_ints(const std::vector<int64_t>& v, std::vector<int64_t> shape);
  static NpyArray from_int32s(const std::vector<int32_t>& v, std::vector<int64_t> shape);
  /// Unicode array ('<U<n>', n = longest string) of the given shape (default: 1-D of v.size()).
  static NpyArray from_strings(const std::vector<std::string>& v, std::vector<int64_t> shape = {-1});
  /// 0-d unicode array, as NumPy writes np.array("neutral").
  static NpyArray scalar_string(const std::string& s);
  static NpyArray scalar_double(double v);
};

/// Ordered by key; written in this order.
using Npz = std::map<std::string, NpyArray>;

/// Parses .npy bytes. `what` names the source in errors ("model.npz:v_template").
NpyArray parse_npy(const std::string& bytes, const std::string& what);
std::string serialize_npy(const NpyArray& a);

NpyArray read_npy(const std::string& path);
void write_npy(const std::string& path, const NpyArray& a);

/// Reads every member of an npz (keys without the ".npy" suffix). Pickled object members are skipped (they
/// cannot be read safely); the plain arrays beside them are returned. Members whose key is in `skip` are neither
/// read nor checked (a caller streams them with NpzArrayStream).
Npz read_npz(const std::string& path, const std::vector<std::string>& skip = {});
/// The keys of an npz's members (names without ".npy"), in directory order, from its directory alone.
std::vector<std::string> npz_keys(const std::string& path);
/// Checks that `path` is a well-formed zip whose every member (stored or deflated) matches its CRC-32; throws Error
/// naming the file and member otherwise. Used before handing a zip-based file to a less careful reader.
void verify_zip_file(const std::string& path);
/// Writes atomically; `compress` deflates each member.
void write_npz(const std::string& path, const Npz& arrays, bool compress = true);

/// Writes an npz without first copying its arrays: members are registered by key (as an array moved in, as a
/// view of the caller's memory, or as a function that fills rows on demand), and commit() writes them in key
/// order, deflating each one in chunks straight into a temporary file beside `path` that is renamed over it
/// when complete (core/file_io.h AtomicFileWriter). The bytes are those write_npz writes for the same arrays.
/// An error in commit() (including one thrown by a fill function) leaves `path` as it was and no temporary.
class NpzWriter {
 public:
  /// Writes rows [first, first + count) of the member into `out` (count * row bytes), C order, little endian,
  /// in the member's dtype. A row is one index of the first dimension; a 0-d array has one row.
  using FillRows = std::function<void(int64_t first, int64_t count, uint8_t* out)>;

  explicit NpzWriter(const std::string& path, bool compress = true);
  /// The array itself (its bytes must hold numel * itemsize bytes).
  void add(const std::string& key, NpyArray a);
  /// numel(shape) * itemsize bytes at `data`, C order, little endian; read during commit(), so they must stay
  /// valid until then.
  void add_view(const std::string& key, DType dtype, size_t itemsize, std::vector<int64_t> shape, const void* data);
  /// A view of `v` (float32 / float64 / int32 / int64), which must hold numel(shape) values (else Error) and stay
  /// alive until commit().
  void add_view(const std::string& key, const std::vector<float>& v, std::vector<int64_t> shape);
  void add_view(const std::string& key, const std::vector<double>& v, std::vector<int64_t> shape);
  void add_view(const std::string& key, const std::vector<int32_t>& v, std::vector<int64_t> shape);
  void add_view(const std::string& key, const std::vector<int64_t>& v, std::vector<int64_t> shape);
  template <class T>
  void add_view(const std::string& key, std::vector<T>&& v, std::vector<int64_t> shape) = delete;  // would dangle
  /// Bytes produced by `fill` during commit(), a few hundred kB at a time (e.g. converted to another dtype).
  void add_rows(const std::string& key, DType dtype, size_t itemsize, std::vector<int64_t> shape, FillRows fill);
  /// Writes the file. Call once.
  void commit();

 private:
  struct Member {
    NpyArray array;  // dtype, itemsize, shape; bytes only when the array was given by value
    const uint8_t* data = nullptr;
    FillRows fill;
  };
  Member& new_member(const std::string& key, DType dtype, size_t itemsize, std::vector<int64_t> shape);
  void add_vector(const std::string& key, DType dtype, size_t itemsize, size_t values, std::vector<int64_t> shape,
                  const void* data);
  std::string path_;
  bool compress_;
  bool committed_ = false;
  std::map<std::string, Member> members_;  // in key order, as write_npz writes an Npz
};

/// One numeric member of an npz read forward in pieces, never whole: for arrays too large to hold, such as the 2D
/// keypoints of a long capture. Each stream has its own file handle and, for a deflated member, its own inflate
/// state (64 kB of input, zlib's 32 kB window), so several streams can read one member at different places (one
/// per camera of a [C, F, ...] array). skip() and read() move forward through the elements in C order; skipped
/// elements are inflated and dropped. Elements are converted as NpyArray::copy_to converts them. finish() reads
/// what is left and checks that the member ends where its header says and matches its CRC-32: a corrupt file is
/// still an Error, though only once finish() is called, so a caller must not take the data as complete before.
/// Errors name the file and the member. A Fortran-order array (of more than one dimension) opens, and reading it
/// is an Error: check fortran_order() and read such a file whole.
class NpzArrayStream {
 public:
  NpzArrayStream(const std::string& path, const std::string& key);
  ~NpzArrayStream();
  NpzArrayStream(const NpzArrayStream&) = delete;
  NpzArrayStream& operator=(const NpzArrayStream&) = delete;

  /// The member's dtype, itemsize and shape (bytes empty).
  const NpyArray& header() const;
  /// Elements consumed so far.
  int64_t position() const;
  bool fortran_order() const;
  void skip(int64_t count);
  /// The next `count` elements into out[0, count) (Error past the end, or for a string array).
  void read(double* out, int64_t count);
  void read(float* out, int64_t count);
  void read(int64_t* out, int64_t count);
  /// Reads to the end of the member and checks its size and CRC-32 (Error otherwise). Reads are refused after it.
  void finish();

 private:
  template <class T>
  void read_as(T* out, int64_t count);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Looks up `key`; throws Error "<file>: missing array '<key>' (<expected>)" when absent.
const NpyArray& npz_get(const Npz& npz, const std::string& key, const std::string& file,
                        const std::string& expected = "");

}  // namespace skelformer
