// NpzArrayStream: a member read forward in pieces gives the elements read_npz gives, and a corrupt member is
// still refused (at the latest by finish()).
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/core/npy.h"

namespace skelformer {
namespace {

std::string tmp_path(const std::string& name) { return ::testing::TempDir() + "/sf_core_as_" + name; }

// [C, F, 5] float32 values that deflate poorly (a hash of the index), beside a small member.
Npz camera_npz(int64_t C, int64_t F) {
  std::vector<float> v(static_cast<size_t>(C * F * 5));
  uint32_t h = 2166136261u;
  for (size_t i = 0; i < v.size(); ++i) {
    h = (h ^ uint32_t(i)) * 16777619u;
    v[i] = float(h % 100000) * 0.01f - 500.f;
  }
  Npz npz;
  npz["data"] = NpyArray::from_floats(v, {C, F, 5});
  npz["name"] = NpyArray::scalar_string("cams");
  return npz;
}

// Expects fn to throw an Error whose message contains `text`.
template <class Fn>
void expect_error(Fn&& fn, const std::string& text) {
  try {
    fn();
    ADD_FAILURE() << "no error; expected one containing '" << text << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

uint32_t get32(const std::string& s, size_t o) {
  uint32_t v;
  std::memcpy(&v, s.data() + o, 4);
  return v;
}

TEST(NpzArrayStream, StreamsPerCameraGiveTheArrayReadWhole) {
  const int64_t C = 3, F = 40000;  // 2.4 MB: many input chunks per camera
  const Npz npz = camera_npz(C, F);
  const std::vector<double> whole = npz.at("data").to_doubles();
  for (bool compress : {true, false}) {
    SCOPED_TRACE(compress ? "deflated" : "stored");
    const std::string path = tmp_path("cams.npz");
    write_npz(path, npz, compress);
    std::vector<std::unique_ptr<NpzArrayStream>> s;
    for (int64_t c = 0; c < C; ++c) {
      s.push_back(std::make_unique<NpzArrayStream>(path, "data"));
      EXPECT_EQ(s[c]->header().shape, (std::vector<int64_t>{C, F, 5}));
      EXPECT_EQ(s[c]->header().dtype, DType::kFloat32);
      EXPECT_TRUE(s[c]->header().bytes.empty());
      s[c]->skip(c * F * 5);
    }
    // Blocks of frames of uneven sizes, every camera in turn, as a triangulation reads them.
    std::vector<double> got(static_cast<size_t>(C * F * 5), -1);
    for (int64_t f = 0, step = 1; f < F; f += step, step = step * 3 % 7001 + 1) {
      const int64_t n = std::min(step, F - f);
      for (int64_t c = 0; c < C; ++c) s[c]->read(got.data() + (c * F + f) * 5, n * 5);
    }
    EXPECT_TRUE(got == whole);
    EXPECT_EQ(s[C - 1]->position(), C * F * 5);
    for (auto& x : s) EXPECT_NO_THROW(x->finish());
    // float and int64 conversions are copy_to's.
    NpzArrayStream f32(path, "data");
    std::vector<float> head(11);
    f32.read(head.data(), 11);
    for (int i = 0; i < 11; ++i) EXPECT_EQ(head[i], float(whole[i]));
  }
}

TEST(NpzArrayStream, ReadsPastTheEndMissingMembersAndStringsAreErrors) {
  const std::string path = tmp_path("small.npz");
  write_npz(path, camera_npz(2, 3), true);
  expect_error([&] { NpzArrayStream x(path, "nothing"); }, "missing array 'nothing'");
  expect_error([&] { NpzArrayStream x(tmp_path("absent.npz"), "data"); }, "absent.npz");
  NpzArrayStream s(path, "data");
  std::vector<double> v(40);
  s.read(v.data(), 25);
  expect_error([&] { s.read(v.data(), 6); }, "elements [25, 31) asked of 30");
  s.finish();
  expect_error([&] { s.read(v.data(), 1); }, "read after finish()");
  NpzArrayStream name(path, "name");
  expect_error([&] { name.read(v.data(), 1); }, "string array read as numbers");
}

TEST(NpzArrayStream, ACorruptMemberIsRefusedByTheReadOrByFinish) {
  const Npz npz = camera_npz(2, 20000);
  const std::string path = tmp_path("corrupt.npz"), bad = tmp_path("corrupt_bad.npz");
  // Stored: a changed byte in the second camera's half passes the first camera's stream, and finish() of the
  // stream that read through it refuses the CRC.
  write_npz(path, npz, false);
  std::string z = read_file(path);
  const size_t central = z.rfind("data.npy") - 46;
  const uint32_t usize = get32(z, central + 24);
  const size_t data = get32(z, central + 42) + 30 + 8;  // local header + name "data.npy"
  z[data + usize - 3] ^= 0x10;
  write_file_atomic(bad, z);
  {
    NpzArrayStream s(bad, "data");
    std::vector<float> v(20000 * 5);
    s.read(v.data(), 20000 * 5);
    expect_error([&] { s.finish(); }, "corrupt_bad.npz:data.npy: CRC mismatch");
  }
  // Deflated: a changed byte late in the member: zlib's error during the read, or the CRC at the end.
  write_npz(path, npz, true);
  z = read_file(path);
  const size_t c2 = z.rfind("data.npy") - 46;
  const uint32_t csize = get32(z, c2 + 20);
  z[get32(z, c2 + 42) + 30 + 8 + csize - 500] ^= 0x21;
  write_file_atomic(bad, z);
  try {
    NpzArrayStream s(bad, "data");
    std::vector<float> v(2 * 20000 * 5);
    s.read(v.data(), static_cast<int64_t>(v.size()));
    s.finish();
    ADD_FAILURE() << "a corrupt member was read without an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt_bad.npz:data.npy"), std::string::npos) << e.what();
  }
  // A directory that claims more bytes than the member holds: the read asks for data that is not there.
  z = read_file(path);
  std::string claim = z;
  const uint32_t more = get32(z, c2 + 24) + 1000;
  std::memcpy(claim.data() + c2 + 24, &more, 4);
  write_file_atomic(bad, claim);
  expect_error(
      [&] {
        NpzArrayStream s(bad, "data");
        std::vector<float> v(2 * 20000 * 5);
        s.read(v.data(), static_cast<int64_t>(v.size()));
        s.finish();
      },
      "corrupt_bad.npz:data.npy: corrupt deflate data");
}

TEST(NpzArrayStream, FortranOrderIsReportedAndItsReadRefused) {
  std::string h = "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }";
  h.append((64 - (10 + h.size() + 1) % 64) % 64, ' ');
  h.push_back('\n');
  std::string b("\x93NUMPY\x01\x00", 8);
  b.push_back(char(h.size() & 0xff));
  b.push_back(char(h.size() >> 8));
  b += h + std::string(24, '\0');
  Npz npz;
  npz["f"] = parse_npy(b, "f");  // read_npz converts it to C order; write it back as the raw bytes instead
  const std::string path = tmp_path("fortran.npz");
  write_npz(path, npz, false);
  std::string z = read_file(path);
  const size_t at = z.find("'fortran_order': False");
  ASSERT_NE(at, std::string::npos);
  z.replace(at, 22, "'fortran_order': True ");
  // (The CRC no longer matches the changed header: only finish() would look.)
  write_file_atomic(path, z);
  NpzArrayStream f(path, "f");
  EXPECT_TRUE(f.fortran_order());
  std::vector<float> v(6);
  expect_error([&] { f.read(v.data(), 6); }, "Fortran-order arrays cannot be read as a stream");
  write_npz(path, npz, false);
  EXPECT_FALSE(NpzArrayStream(path, "f").fortran_order());
}

}  // namespace
}  // namespace skelformer
