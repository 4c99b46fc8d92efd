#include <gtest/gtest.h>
#include <torch/torch.h>

#include <zlib.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"
#include "skelformer/core/tensor_npy.h"

namespace skelformer {
namespace {

std::string tmp_path(const std::string& name) { return ::testing::TempDir() + "/sf_core_" + name; }

TEST(Npy, RoundTripsEveryWrittenDtypeStoredAndCompressed) {
  Npz npz;
  npz["f32"] = NpyArray::from_floats({1.5f, -2.f, 3.25f, 0.f, 7.f, 8.f}, {2, 3});
  npz["f64"] = NpyArray::from_doubles({3.141592653589793}, {1});
  npz["i64"] = NpyArray::from_ints({-1, 2, 1LL << 40}, {3});
  npz["i32"] = NpyArray::from_int32s({5, 6}, {1, 2});
  npz["names"] = NpyArray::from_strings({"nose", "left_eye", "ümlaut"});
  npz["gender"] = NpyArray::scalar_string("neutral");
  for (bool compress : {false, true}) {
    SCOPED_TRACE(compress);
    auto path = tmp_path(compress ? "c.npz" : "s.npz");
    write_npz(path, npz, compress);
    Npz back = read_npz(path);
    ASSERT_EQ(back.size(), npz.size());
    EXPECT_EQ(back["f32"].shape, (std::vector<int64_t>{2, 3}));
    EXPECT_EQ(back["f32"].to_doubles()[3 - 1], 3.25);
    EXPECT_EQ(back["f64"].to_doubles()[0], 3.141592653589793);
    EXPECT_EQ(back["i64"].to_ints()[2], 1LL << 40);
    EXPECT_EQ(back["i32"].dtype, DType::kInt32);
    EXPECT_EQ(back["names"].to_strings(), (std::vector<std::string>{"nose", "left_eye", "ümlaut"}));
    EXPECT_TRUE(back["gender"].shape.empty());
    EXPECT_EQ(back["gender"].to_strings()[0], "neutral");
  }
}

TEST(Npy, WritesIdenticalBytesEveryTime) {
  Npz npz;
  npz["a"] = NpyArray::from_floats({1, 2, 3}, {3});
  write_npz(tmp_path("d1.npz"), npz);
  write_npz(tmp_path("d2.npz"), npz);
  EXPECT_EQ(read_file(tmp_path("d1.npz")), read_file(tmp_path("d2.npz")));
}

TEST(Npy, ReadsFortranOrderAndBigEndian) {
  // 2x3 float64 in Fortran order: memory holds columns (1,4),(2,5),(3,6).
  auto make = [](const std::string& descr, bool fortran, const std::vector<uint8_t>& payload) {
    std::string h = "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") +
                    ", 'shape': (2, 3), }";
    h.append((64 - (10 + h.size() + 1) % 64) % 64, ' ');
    h.push_back('\n');
    std::string b("\x93NUMPY\x01\x00", 8);
    b.push_back(char(h.size() & 0xff));
    b.push_back(char(h.size() >> 8));
    return b + h + std::string(payload.begin(), payload.end());
  };
  std::vector<double> cols = {1, 4, 2, 5, 3, 6};
  std::vector<uint8_t> p(48);
  std::memcpy(p.data(), cols.data(), 48);
  auto a = parse_npy(make("<f8", true, p), "fortran");
  EXPECT_EQ(a.to_doubles(), (std::vector<double>{1, 2, 3, 4, 5, 6}));

  std::vector<uint8_t> be;
  for (int v = 1; v <= 6; ++v) {
    be.push_back(0); be.push_back(0); be.push_back(0); be.push_back(uint8_t(v));
  }
  auto b = parse_npy(make(">i4", false, be), "bigendian");
  EXPECT_EQ(b.to_ints(), (std::vector<int64_t>{1, 2, 3, 4, 5, 6}));
}

TEST(Npy, TruncatedAndMalformedFilesGiveErrorsNamingTheFile) {
  Npz npz;
  npz["v_template"] = NpyArray::from_floats(std::vector<float>(300, 1.f), {100, 3});
  auto path = tmp_path("trunc.npz");
  write_npz(path, npz, false);
  std::string bytes = read_file(path);
  write_file_atomic(path, bytes.substr(0, bytes.size() / 2));
  try {
    read_npz(path);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_npy("garbage", "x"), Error);
  std::string obj = "\x93NUMPY\x01\x00";
  obj = std::string(obj.data(), 8);
  std::string h = "{'descr': '|O', 'fortran_order': False, 'shape': (1,), }\n";
  obj.push_back(char(h.size()));
  obj.push_back(0);
  EXPECT_THROW(parse_npy(obj + h + std::string(8, '\0'), "objects"), Error);
  // Flipping a payload byte of a stored member must trip the CRC check.
  write_npz(path, npz, false);
  bytes = read_file(path);
  bytes[200] ^= 0x5a;
  write_file_atomic(path, bytes);
  EXPECT_THROW(read_npz(path), Error);
}

TEST(Npy, MissingKeyErrorListsWhatTheFileHas) {
  Npz npz;
  npz["f"] = NpyArray::from_int32s({0, 1, 2}, {1, 3});
  try {
    npz_get(npz, "weights", "model.npz", "[V, J]");
    FAIL();
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("model.npz"), std::string::npos);
    EXPECT_NE(m.find("weights"), std::string::npos);
    EXPECT_NE(m.find("[V, J]"), std::string::npos);
  }
}

TEST(TensorNpy, ConvertsBothWaysAndChecksShapes) {
  auto t = torch::arange(24, torch::kFloat).reshape({2, 3, 4});
  auto a = tensor_to_npy(t);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3, 4}));
  auto back = npy_to_tensor(a, "t");
  EXPECT_TRUE(torch::equal(back, t));
  EXPECT_NO_THROW(check_shape(t, {"B", 3, 4}, "x", "test"));
  EXPECT_THROW(check_shape(t, {"B", 52, 3}, "x", "test"), Error);
  EXPECT_THROW(check_shape(t, {"B", 3}, "x", "test"), Error);
  auto n = t.clone();
  n[0][0][0] = std::nan("");
  EXPECT_THROW(check_shape(n, {"B", 3, 4}, "x", "test", /*finite=*/true), Error);
}

}  // namespace
}  // namespace skelformer

namespace skelformer {
namespace {

void put32(std::string& s, size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) s[at + k] = char((v >> (8 * k)) & 0xff);
}

TEST(Npy, SkipsPickledMembersButKeepsThePlainArrays) {
  // An npz whose member "joint2num" declares an object dtype, as official SMPL-X files carry.
  Npz npz;
  npz["v_template"] = NpyArray::from_floats({1, 2, 3}, {1, 3});
  npz["joint2num"] = NpyArray::from_floats({0}, {1});
  auto path = ::testing::TempDir() + "/sf_core_obj.npz";
  write_npz(path, npz, /*compress=*/false);
  std::string z = read_file(path);
  std::string member = serialize_npy(npz["joint2num"]);
  std::string pickled = member;
  pickled.replace(pickled.find("<f4"), 3, "|O'");
  pickled.replace(pickled.find("|O''"), 4, "|O' ");  // keep the byte count
  ASSERT_EQ(pickled.size(), member.size());
  size_t data = z.find(member);
  ASSERT_NE(data, std::string::npos);
  z.replace(data, member.size(), pickled);
  uint32_t crc = crc32(0L, reinterpret_cast<const Bytef*>(pickled.data()), static_cast<uInt>(pickled.size()));
  size_t local = z.find("joint2num.npy") - 30, central = z.rfind("joint2num.npy") - 46;
  put32(z, local + 14, crc);
  put32(z, central + 16, crc);
  write_file_atomic(path, z);
  EXPECT_THROW(parse_npy(pickled, "joint2num"), Error);
  Npz back = read_npz(path);
  EXPECT_EQ(back.count("joint2num"), 0u);
  ASSERT_EQ(back.count("v_template"), 1u);
  EXPECT_EQ(back["v_template"].to_doubles()[2], 3.0);
}

}  // namespace
}  // namespace skelformer

// ---- streaming reader and writer (docs/memory.md) ----
namespace skelformer {
namespace {

void add16(std::string& s, uint16_t v) { s.push_back(char(v & 0xff)); s.push_back(char(v >> 8)); }
void add32(std::string& s, uint32_t v) { add16(s, uint16_t(v & 0xffff)); add16(s, uint16_t(v >> 16)); }
void add64(std::string& s, uint64_t v) { add32(s, uint32_t(v)); add32(s, uint32_t(v >> 32)); }
uint32_t get32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | uint8_t(s[at + k]);
  return v;
}

std::string deflate_once(const std::string& in) {  // one deflate call over the whole input, the writer's settings
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, Z_BEST_SPEED, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&zs, in.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// The npz as a writer that assembles the whole file in memory writes it: every member serialised, deflated in
// one call, local headers, central directory and end record; the bytes the streaming writer must reproduce.
std::string npz_in_memory(const Npz& arrays, bool compress) {
  std::string zip, cd;
  for (const auto& [key, arr] : arrays) {
    const std::string raw = serialize_npy(arr);
    const std::string body = compress ? deflate_once(raw) : raw;
    const uint32_t crc = crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size()));
    const std::string name = key + ".npy";
    const uint32_t off = uint32_t(zip.size());
    add32(zip, 0x04034b50); add16(zip, 20); add16(zip, 0); add16(zip, compress ? 8 : 0); add16(zip, 0);
    add16(zip, 0x21); add32(zip, crc); add32(zip, uint32_t(body.size())); add32(zip, uint32_t(raw.size()));
    add16(zip, uint16_t(name.size())); add16(zip, 0);
    zip += name + body;
    add32(cd, 0x02014b50); add16(cd, 20); add16(cd, 20); add16(cd, 0); add16(cd, compress ? 8 : 0); add16(cd, 0);
    add16(cd, 0x21); add32(cd, crc); add32(cd, uint32_t(body.size())); add32(cd, uint32_t(raw.size()));
    add16(cd, uint16_t(name.size())); add16(cd, 0); add16(cd, 0); add16(cd, 0); add16(cd, 0); add32(cd, 0);
    add32(cd, off);
    cd += name;
  }
  const uint32_t cd_off = uint32_t(zip.size());
  zip += cd;
  add32(zip, 0x06054b50); add16(zip, 0); add16(zip, 0); add16(zip, uint16_t(arrays.size()));
  add16(zip, uint16_t(arrays.size())); add32(zip, uint32_t(cd.size())); add32(zip, cd_off); add16(zip, 0);
  return zip;
}

// Floats that deflate poorly (so that the compressed member spans several of the reader's chunks too).
std::vector<float> noise(size_t n, uint32_t seed) {
  std::vector<float> v(n);
  for (auto& x : v) {
    seed = seed * 1664525u + 1013904223u;
    x = float(int32_t(seed)) * 1e-6f;
  }
  return v;
}

// Arrays larger than the writer's and the reader's chunks, beside small ones of every written kind.
Npz large_npz() {
  Npz npz;
  npz["big"] = NpyArray::from_floats(noise(3 * 120001, 7), {120001, 3});  // 1.4 MB, deflates to about as much
  std::vector<double> ramp(200000);
  for (size_t i = 0; i < ramp.size(); ++i) ramp[i] = 0.25 * double(i);
  npz["ramp"] = NpyArray::from_doubles(ramp, {1000, 200});  // deflates well
  npz["ids"] = NpyArray::from_int32s(std::vector<int32_t>(70000, -3), {70000});
  npz["empty"] = NpyArray::from_floats({}, {0, 3});
  npz["layout"] = NpyArray::scalar_string("wholebody65");
  npz["fps"] = NpyArray::scalar_double(29.97);
  return npz;
}

void expect_same_arrays(const Npz& a, const Npz& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [key, x] : a) {
    SCOPED_TRACE(key);
    ASSERT_EQ(b.count(key), 1u);
    const NpyArray& y = b.at(key);
    EXPECT_EQ(x.dtype, y.dtype);
    EXPECT_EQ(x.itemsize, y.itemsize);
    EXPECT_EQ(x.shape, y.shape);
    EXPECT_TRUE(x.bytes == y.bytes);
  }
}

TEST(NpzStream, WritesTheBytesOfTheWholeFileInMemoryWriter) {
  const Npz npz = large_npz();
  for (bool compress : {true, false}) {
    SCOPED_TRACE(compress);
    const std::string path = tmp_path(compress ? "stream_c.npz" : "stream_s.npz");
    write_npz(path, npz, compress);
    const std::string got = read_file(path), want = npz_in_memory(npz, compress);
    EXPECT_EQ(got.size(), want.size());
    EXPECT_TRUE(got == want) << "the streamed npz differs from the in-memory one";
  }
}

TEST(NpzStream, ViewsRowsAndMovedArraysWriteTheSameFile) {
  const Npz npz = large_npz();
  const std::string a = tmp_path("stream_ref.npz"), b = tmp_path("stream_kinds.npz");
  write_npz(a, npz);
  const std::vector<float> big = npz.at("big").to_floats();
  std::vector<int32_t> ids(70000, -3);
  NpzWriter w(b);
  w.add_view("big", big, {120001, 3});
  w.add_view("ids", ids, {70000});
  int calls = 0;
  const NpyArray& ramp = npz.at("ramp");  // float64 rows, produced on demand
  w.add_rows("ramp", DType::kFloat64, 8, {1000, 200}, [&](int64_t first, int64_t count, uint8_t* out) {
    ++calls;
    ramp.copy_to(reinterpret_cast<double*>(out), first * 200, count * 200);
  });
  w.add("layout", NpyArray::scalar_string("wholebody65"));
  w.add_rows("fps", DType::kFloat64, 8, {}, [](int64_t first, int64_t count, uint8_t* out) {
    ASSERT_EQ(first, 0);
    ASSERT_EQ(count, 1);
    const double v = 29.97;
    std::memcpy(out, &v, 8);
  });
  w.add_view("empty", DType::kFloat32, 4, {0, 3}, nullptr);
  w.commit();
  EXPECT_GT(calls, 1);  // 1.6 MB of rows: more than one chunk
  EXPECT_TRUE(read_file(a) == read_file(b));
  EXPECT_THROW(w.commit(), InternalError);
}

TEST(NpzStream, ReadsBackDeflatedAndStoredMembersAndVerifiesThem) {
  const Npz npz = large_npz();
  for (bool compress : {true, false}) {
    SCOPED_TRACE(compress);
    const std::string path = tmp_path("stream_rt.npz");
    write_npz(path, npz, compress);
    expect_same_arrays(npz, read_npz(path));
    EXPECT_NO_THROW(verify_zip_file(path));
  }
}

// The npz of `z` (one written by write_npz) with its directory in zip64 form, as NumPy and zip64 writers make
// it: the entry's sizes and offset 0xffffffff with the real ones in a zip64 extra field, a zip64 end record
// and locator, and an end record whose count and offset point to them.
std::string as_zip64(const std::string& z) {
  const size_t eocd = z.size() - 22;
  const uint16_t entries = uint16_t(uint8_t(z[eocd + 10]) | (uint8_t(z[eocd + 11]) << 8));
  size_t p = get32(z, eocd + 16);
  std::string out = z.substr(0, p), cd;
  for (uint16_t e = 0; e < entries; ++e) {
    const uint32_t csize = get32(z, p + 20), usize = get32(z, p + 24), loff = get32(z, p + 42);
    const uint16_t nlen = uint16_t(uint8_t(z[p + 28]) | (uint8_t(z[p + 29]) << 8));
    std::string entry = z.substr(p, 46);
    put32(entry, 20, 0xffffffffu);
    put32(entry, 24, 0xffffffffu);
    put32(entry, 42, 0xffffffffu);
    entry[30] = 28;  // extra field length
    entry[31] = 0;
    entry += z.substr(p + 46, nlen);
    add16(entry, 0x0001); add16(entry, 24); add64(entry, usize); add64(entry, csize); add64(entry, loff);
    cd += entry;
    p += 46 + nlen;
  }
  const uint64_t cd_off = out.size(), e64 = cd_off + cd.size();
  out += cd;
  add32(out, 0x06064b50); add64(out, 44); add16(out, 45); add16(out, 45); add32(out, 0); add32(out, 0);
  add64(out, entries); add64(out, entries); add64(out, cd.size()); add64(out, cd_off);
  add32(out, 0x07064b50); add32(out, 0); add64(out, e64); add32(out, 1);
  add32(out, 0x06054b50); add16(out, 0); add16(out, 0); add16(out, 0xffff); add16(out, 0xffff);
  add32(out, 0xffffffffu); add32(out, 0xffffffffu); add16(out, 0);
  return out;
}

TEST(NpzStream, ReadsZip64Members) {
  const Npz npz = large_npz();
  for (bool compress : {true, false}) {
    SCOPED_TRACE(compress);
    const std::string path = tmp_path("stream_z64.npz");
    write_npz(path, npz, compress);
    const std::string z64 = as_zip64(read_file(path));
    write_file_atomic(path, z64);
    expect_same_arrays(npz, read_npz(path));
    EXPECT_NO_THROW(verify_zip_file(path));
    // A zip64 end record that is not one: named, not read past.
    std::string bad = z64;
    put32(bad, bad.size() - 22 - 20 + 8, uint32_t(bad.size() - 30));
    write_file_atomic(path, bad);
    EXPECT_THROW(read_npz(path), Error);
    EXPECT_THROW(verify_zip_file(path), Error);
  }
}

// Expects read_npz and verify_zip_file to refuse `bytes` with an error naming the file and containing `what`.
void expect_refused(const std::string& bytes, const std::string& what) {
  const std::string path = tmp_path("stream_bad.npz");
  write_file_atomic(path, bytes);
  for (int verify = 0; verify < 2; ++verify) {
    SCOPED_TRACE(verify ? "verify_zip_file" : "read_npz");
    try {
      if (verify) verify_zip_file(path);
      else read_npz(path);
      ADD_FAILURE() << "expected an error containing '" << what << "'";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(path), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
    }
  }
}

TEST(NpzStream, TruncatedOrCorruptMembersAreRefusedNamingTheMember) {
  Npz npz;
  npz["big"] = NpyArray::from_floats(noise(400000, 3), {400000});  // 1.6 MB, compressed over several chunks
  const std::string path = tmp_path("stream_src.npz");
  write_npz(path, npz, true);
  const std::string z = read_file(path);
  const size_t central = z.rfind("big.npy") - 46, local = 0;
  const uint32_t csize = get32(z, central + 20), usize = get32(z, central + 24);
  ASSERT_GT(csize, 4u << 18);

  // The file cut short: its end records are gone.
  expect_refused(z.substr(0, z.size() / 2), "no end-of-directory record");
  // The directory claims less compressed data than the stream needs: the input ends early.
  std::string s = z;
  put32(s, central + 20, csize / 2);
  expect_refused(s, "big.npy: corrupt deflate data");
  // It claims more bytes than the stream inflates to, or fewer.
  s = z;
  put32(s, central + 24, usize + 100);
  expect_refused(s, "big.npy: corrupt deflate data");
  s = z;
  put32(s, central + 24, usize - 100);
  expect_refused(s, "big.npy: corrupt deflate data");
  // More than deflate could ever give: refused before anything is allocated.
  s = z;
  put32(s, central + 20, 100);
  expect_refused(s, "cannot inflate to the");
  // A byte of the compressed data changed late in the member: zlib's error or the CRC.
  s = z;
  s[local + 30 + 7 + csize - 1000] ^= 0x21;
  expect_refused(s, "big.npy");
  // The member's data run past the end of the file.
  s = z;
  put32(s, central + 42, uint32_t(z.size() - 40));
  expect_refused(s, "big.npy");
  s = z;
  put32(s, central + 20, uint32_t(z.size()));
  expect_refused(s, "big.npy: truncated member");
  // A stored member whose last byte changed: the CRC.
  write_npz(path, npz, false);
  s = read_file(path);
  s[30 + 7 + get32(s, s.rfind("big.npy") - 46 + 24) - 1] ^= 0x01;
  expect_refused(s, "big.npy: CRC mismatch");
}

TEST(NpzStream, AFailedWriteLeavesNoFileAtThePathAndNoTemporary) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / "sf_core_stream_fail";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "out.npz").string();
  const std::vector<float> big = noise(300000, 5);
  auto failing = [&](bool compress) {
    NpzWriter w(path, compress);
    w.add_view("a", big, {300000});
    w.add_rows("b", DType::kFloat32, 4, {300000}, [](int64_t first, int64_t, uint8_t* out) {
      if (first > 0) SF_THROW("out of data at row {}", first);  // after one chunk has been written
      std::memset(out, 0, 4);
    });
    w.commit();
  };
  for (bool compress : {true, false}) {
    SCOPED_TRACE(compress);
    EXPECT_THROW(failing(compress), Error);
    EXPECT_FALSE(fs::exists(path));
    EXPECT_TRUE(fs::is_empty(dir)) << "a temporary file was left behind";
  }
  // A file already at the path stays as it was.
  Npz before;
  before["x"] = NpyArray::from_floats({1, 2, 3}, {3});
  write_npz(path, before);
  const std::string old = read_file(path);
  EXPECT_THROW(failing(true), Error);
  EXPECT_EQ(read_file(path), old);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  // A view that does not hold its shape, a key given twice, a folder that is not there.
  NpzWriter w(path);
  EXPECT_THROW(w.add_view("a", big, {299999}), Error);
  w.add_view("a", big, {300000});
  EXPECT_THROW(w.add("a", NpyArray::scalar_double(1)), Error);
  try {
    write_npz((dir / "no" / "such.npz").string(), before);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("such.npz: cannot open for writing"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_file(path), old);
  fs::remove_all(dir);
}

TEST(NpzStream, AtomicFileWriterPatchesBytesAndCleansUpWithoutCommit) {
  const std::string path = tmp_path("atomic.bin");
  std::remove(path.c_str());
  {
    AtomicFileWriter w(path);
    w.write("abcdef", 6);
    w.write_at(1, "XY", 2);
    w.write("gh", 2);
    EXPECT_EQ(w.size(), 8u);
    EXPECT_FALSE(path_exists(path));  // nothing at the path before commit()
    w.commit();
  }
  EXPECT_EQ(read_file(path), "aXYdefgh");
  {
    AtomicFileWriter w(path);
    w.write("new", 3);
  }  // no commit: the old file stays, the temporary goes
  EXPECT_EQ(read_file(path), "aXYdefgh");
  EXPECT_FALSE(path_exists(path + ".tmp." + std::to_string(::getpid())));
}

TEST(NpyConvert, FloatsAndRangesAreTheDoublesNarrowed) {
  Npz npz;
  npz["f64"] = NpyArray::from_doubles({1e300, -0.1, 1.0 / 3, std::nan(""), 1e-50}, {5});
  npz["i64"] = NpyArray::from_ints({(1LL << 53) + 1, -7, 0}, {3});
  npz["f32"] = NpyArray::from_floats({1.5f, -2.f, 0.1f}, {3});
  NpyArray half;  // float16 1.0, -2.0, 65504
  half.dtype = DType::kFloat16;
  half.itemsize = 2;
  half.shape = {3};
  half.bytes = {0x00, 0x3c, 0x00, 0xc0, 0xff, 0x7b};
  npz["f16"] = half;
  for (const auto& [key, a] : npz) {
    SCOPED_TRACE(key);
    const std::vector<double> d = a.to_doubles();
    const std::vector<float> f = a.to_floats();
    ASSERT_EQ(f.size(), d.size());
    for (size_t i = 0; i < d.size(); ++i) {
      const float want = static_cast<float>(d[i]);
      EXPECT_EQ(std::memcmp(&f[i], &want, 4), 0) << i;
    }
    for (int64_t first = 0; first < a.numel(); ++first) {  // every range
      for (int64_t count = 0; first + count <= a.numel(); ++count) {
        std::vector<double> part(size_t(count) + 1, -1);
        a.copy_to(part.data(), first, count);
        for (int64_t i = 0; i < count; ++i)
          EXPECT_TRUE(part[i] == d[first + i] || (std::isnan(part[i]) && std::isnan(d[first + i])));
        EXPECT_EQ(part[count], -1);  // nothing written past the range
      }
    }
  }
  std::vector<int64_t> ints(2);
  npz["i64"].copy_to(ints.data(), 1);
  EXPECT_EQ(ints, (std::vector<int64_t>{-7, 0}));
  npz["f32"].copy_to(ints.data(), 0, 2);  // truncated, as to_ints does
  EXPECT_EQ(ints, (std::vector<int64_t>{1, -2}));
  EXPECT_THROW(npz["f64"].copy_to(ints.data(), 0, 1), Error);
  EXPECT_THROW(NpyArray::scalar_string("x").to_floats(), Error);
  EXPECT_THROW(npz["f32"].copy_to(ints.data(), 2, 2), InternalError);  // past the end
}

}  // namespace
}  // namespace skelformer
