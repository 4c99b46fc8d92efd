#include "skelformer/io/bvh_io.h"

#include <torch/torch.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <iterator>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"

namespace skelformer {
namespace {

struct Token {
  std::string text;
  int line;
};

std::vector<Token> tokenize(const std::string& s) {
  std::vector<Token> out;
  int line = 1;
  size_t i = 0;
  while (i < s.size()) {
    char c = s[i];
    if (c == '\n') {
      ++line, ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (c == '{' || c == '}') {
      out.push_back({std::string(1, c), line});
      ++i;
    } else {
      size_t j = i;
      while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j])) && s[j] != '{' && s[j] != '}') ++j;
      out.push_back({s.substr(i, j - i), line});
      i = j;
    }
  }
  return out;
}

class Parser {
 public:
  Parser(std::vector<Token> t, std::string what) : tok_(std::move(t)), what_(std::move(what)) {}

  const Token& next(const char* expected) {
    SF_THROW_IF(pos_ >= tok_.size(), "{}: unexpected end of file, expected {}", what_, expected);
    return tok_[pos_++];
  }
  const Token& peek() const {
    SF_THROW_IF(pos_ >= tok_.size(), "{}: unexpected end of file", what_);
    return tok_[pos_];
  }
  bool done() const { return pos_ >= tok_.size(); }
  void expect(const std::string& s) {
    const auto& t = next(s.c_str());
    SF_THROW_IF(t.text != s, "{}:{}: expected '{}', found '{}'", what_, t.line, s, t.text);
  }
  double number(const char* field) {
    const auto& t = next(field);
    char* end = nullptr;
    double v = std::strtod(t.text.c_str(), &end);
    SF_THROW_IF(end == t.text.c_str() || *end != '\0' || !std::isfinite(v), "{}:{}: {} must be a number, found '{}'",
                what_, t.line, field, t.text);
    return v;
  }
  const std::string& what() const { return what_; }
  size_t pos() const { return pos_; }

 private:
  std::vector<Token> tok_;
  std::string what_;
  size_t pos_ = 0;
};

BvhChannel parse_channel(const Token& t, const std::string& what) {
  static const std::pair<const char*, BvhChannel> names[] = {
      {"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
      {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
      {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
  for (const auto& [n, c] : names)
    if (t.text == n) return c;
  SF_THROW("{}:{}: unknown channel '{}' (expected X/Y/Z position or rotation)", what, t.line, t.text);
}

void parse_joint(Parser& p, BvhMotion& m, int parent, int& channel_count) {
  // Called after ROOT/JOINT: name { OFFSET x y z CHANNELS n ... (JOINT ... | End Site {...})* }
  BvhJoint j;
  j.name = p.next("a joint name").text;
  j.parent = parent;
  p.expect("{");
  p.expect("OFFSET");
  for (int a = 0; a < 3; ++a) j.offset[a] = p.number("OFFSET");
  p.expect("CHANNELS");
  const auto& nt = p.peek();
  double n = p.number("the channel count");
  SF_THROW_IF(n < 0 || n > 6 || n != std::floor(n), "{}:{}: channel count must be 0..6, found {}", p.what(), nt.line, n);
  for (int c = 0; c < static_cast<int>(n); ++c) j.channels.push_back(parse_channel(p.next("a channel"), p.what()));
  j.channel_start = channel_count;
  channel_count += static_cast<int>(j.channels.size());
  const int me = static_cast<int>(m.joints.size());
  m.joints.push_back(j);
  while (true) {
    const auto& t = p.next("JOINT, End Site or '}'");
    if (t.text == "}") break;
    if (t.text == "JOINT") {
      parse_joint(p, m, me, channel_count);
    } else if (t.text == "End") {
      p.expect("Site");
      p.expect("{");
      p.expect("OFFSET");
      m.joints[me].has_end_site = true;
      for (int a = 0; a < 3; ++a) m.joints[me].end_offset[a] = p.number("End Site OFFSET");
      p.expect("}");
    } else {
      SF_THROW("{}:{}: expected JOINT, End Site or '}}' in joint '{}', found '{}'", p.what(), t.line,
               m.joints[me].name, t.text);
    }
  }
}

// Rotation about one axis for angles [F] (radians) -> [F, 3, 3].
at::Tensor axis_rotation(const at::Tensor& angle, int axis) {
  auto c = torch::cos(angle), s = torch::sin(angle);
  auto one = torch::ones_like(angle), zero = torch::zeros_like(angle);
  std::vector<at::Tensor> e;
  if (axis == 0) e = {one, zero, zero, zero, c, -s, zero, s, c};
  if (axis == 1) e = {c, zero, s, zero, one, zero, -s, zero, c};
  if (axis == 2) e = {c, -s, zero, s, c, zero, zero, zero, one};
  return torch::stack(e, -1).view({angle.size(0), 3, 3});
}

}  // namespace

int BvhMotion::index(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

BvhMotion parse_bvh(const std::string& text, const std::string& what) {
  Parser p(tokenize(text), what);
  BvhMotion m;
  p.expect("HIERARCHY");
  p.expect("ROOT");
  int channels = 0;
  parse_joint(p, m, -1, channels);
  m.num_channels = channels;
  p.expect("MOTION");
  p.expect("Frames:");
  double frames = p.number("Frames:");
  SF_THROW_IF(frames < 0 || frames != std::floor(frames), "{}: 'Frames:' must be a non-negative integer", what);
  m.num_frames = static_cast<int64_t>(frames);
  p.expect("Frame");
  p.expect("Time:");
  m.frame_time = p.number("Frame Time:");
  SF_THROW_IF(m.frame_time <= 0, "{}: 'Frame Time:' must be > 0 seconds, found {}", what, m.frame_time);
  m.values.resize(static_cast<size_t>(m.num_frames * m.num_channels));
  for (auto& v : m.values) {
    SF_THROW_IF(p.done(), "{}: the file has fewer values than Frames ({}) x channels ({})", what, m.num_frames,
                m.num_channels);
    v = p.number("a motion value");
  }
  SF_THROW_IF(!p.done(), "{}: extra values after {} frames of {} channels (line {})", what, m.num_frames,
              m.num_channels, p.peek().line);
  return m;
}

BvhMotion read_bvh(const std::string& path) { return parse_bvh(read_file(path), path); }

namespace {
// The BVH text of `m`, handed to `sink` in pieces: the hierarchy, then the motion a block of frames at a time, so
// that writing a long motion never holds its whole text.
void format_bvh_to(const BvhMotion& m, const std::function<void(const char*, size_t)>& sink) {
  const int64_t N = static_cast<int64_t>(m.joints.size());
  SF_THROW_IF(N == 0 || m.joints[0].parent != -1, "format_bvh: the first joint must be the root");
  SF_THROW_IF(static_cast<int64_t>(m.values.size()) != m.num_frames * m.num_channels,
              "format_bvh: {} values for {} frames of {} channels", m.values.size(), m.num_frames, m.num_channels);
  SF_THROW_IF(!(m.frame_time > 0), "format_bvh: frame_time must be > 0, got {}", m.frame_time);
  static const char* kNames[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  fmt::memory_buffer out;
  auto put = [&](int depth, const std::string& line) {
    for (int i = 0; i < depth; ++i) fmt::format_to(std::back_inserter(out), "  ");
    fmt::format_to(std::back_inserter(out), "{}\n", line);
  };
  auto vec = [](const std::array<double, 3>& v) { return fmt::format("{:.6f} {:.6f} {:.6f}", v[0], v[1], v[2]); };
  // Depth-first nesting: the open joints form a stack; a joint's parent must be on it.
  std::vector<int> stack;
  auto close_top = [&] {  // the innermost open joint: its end site, then its closing brace
    const int depth = static_cast<int>(stack.size());
    const auto& top = m.joints[stack.back()];
    if (top.has_end_site) {
      put(depth, "End Site");
      put(depth, "{");
      put(depth + 1, "OFFSET " + vec(top.end_offset));
      put(depth, "}");
    }
    stack.pop_back();
    put(depth - 1, "}");
  };
  int channels = 0;
  put(0, "HIERARCHY");
  for (int64_t j = 0; j < N; ++j) {
    const auto& jt = m.joints[j];
    while (!stack.empty() && stack.back() != jt.parent) close_top();
    SF_THROW_IF(j > 0 && stack.empty(), "format_bvh: joint '{}' (index {}) does not follow its parent's subtree "
                "(the joints must be in depth-first order)", jt.name, j);
    SF_THROW_IF(jt.channel_start != channels, "format_bvh: joint '{}' starts at channel {}, expected {}", jt.name,
                jt.channel_start, channels);
    const int depth = static_cast<int>(stack.size());
    put(depth, fmt::format("{} {}", j == 0 ? "ROOT" : "JOINT", jt.name));
    put(depth, "{");
    put(depth + 1, "OFFSET " + vec(jt.offset));
    std::string ch = fmt::format("CHANNELS {}", jt.channels.size());
    for (auto c : jt.channels) ch += std::string(" ") + kNames[static_cast<int>(c)];
    put(depth + 1, ch);
    channels += static_cast<int>(jt.channels.size());
    stack.push_back(static_cast<int>(j));
  }
  SF_THROW_IF(channels != m.num_channels, "format_bvh: the joints have {} channels, num_channels is {}", channels,
              m.num_channels);
  while (!stack.empty()) close_top();
  fmt::format_to(std::back_inserter(out), "MOTION\nFrames: {}\nFrame Time: {:.10f}\n", m.num_frames, m.frame_time);
  for (int64_t f = 0; f < m.num_frames; ++f) {
    for (int64_t c = 0; c < m.num_channels; ++c)
      fmt::format_to(std::back_inserter(out), "{}{:.6f}", c ? " " : "", m.values[f * m.num_channels + c]);
    fmt::format_to(std::back_inserter(out), "\n");
    if (out.size() >= (size_t(1) << 18)) {  // 256 kB at a time
      sink(out.data(), out.size());
      out.clear();
    }
  }
  sink(out.data(), out.size());
}
}  // namespace

std::string format_bvh(const BvhMotion& m) {
  std::string text;
  format_bvh_to(m, [&](const char* p, size_t n) { text.append(p, n); });
  return text;
}

void write_bvh(const std::string& path, const BvhMotion& m) {
  AtomicFileWriter file(path);  // a failed write leaves `path` as it was
  format_bvh_to(m, [&](const char* p, size_t n) { file.write(p, n); });
  file.commit();
}



at::Tensor bvh_rest_positions(const BvhMotion& m) {
  const int64_t N = static_cast<int64_t>(m.joints.size());
  auto pos = torch::zeros({N, 3}, torch::kDouble);
  auto a = pos.accessor<double, 2>();
  for (int64_t j = 0; j < N; ++j) {
    const auto& jt = m.joints[j];
    for (int k = 0; k < 3; ++k) a[j][k] = (jt.parent >= 0 ? a[jt.parent][k] : 0.0) + jt.offset[k];
  }
  return pos;
}

at::Tensor bvh_rest_end_positions(const BvhMotion& m) {
  auto pos = bvh_rest_positions(m);
  auto out = pos.clone();
  auto a = out.accessor<double, 2>();
  for (size_t j = 0; j < m.joints.size(); ++j)
    if (m.joints[j].has_end_site)
      for (int k = 0; k < 3; ++k) a[j][k] += m.joints[j].end_offset[k];
  return out;
}

BvhPose bvh_forward(const BvhMotion& m, int64_t first, int64_t count) {
  SF_THROW_IF(first < 0 || first > m.num_frames, "bvh_forward: first frame {} outside [0, {}]", first, m.num_frames);
  if (count < 0 || first + count > m.num_frames) count = m.num_frames - first;
  const int64_t F = count, N = static_cast<int64_t>(m.joints.size()), C = m.num_channels;
  auto values = torch::from_blob(const_cast<double*>(m.values.data()), {m.num_frames, C}, torch::kDouble)
                    .slice(0, first, first + F);
  constexpr double kDeg = M_PI / 180.0;
  std::vector<at::Tensor> local(N), global(N), position(N);
  for (int64_t j = 0; j < N; ++j) {
    const auto& jt = m.joints[j];
    auto R = torch::eye(3, torch::kDouble).expand({F, 3, 3});
    auto offset = torch::tensor({jt.offset[0], jt.offset[1], jt.offset[2]}, torch::kDouble).expand({F, 3});
    at::Tensor pos_channels = offset.clone();
    bool has_position = false;
    for (size_t c = 0; c < jt.channels.size(); ++c) {
      auto v = values.select(1, jt.channel_start + static_cast<int64_t>(c));
      switch (jt.channels[c]) {
        case BvhChannel::kXposition: pos_channels.select(1, 0).copy_(v), has_position = true; break;
        case BvhChannel::kYposition: pos_channels.select(1, 1).copy_(v), has_position = true; break;
        case BvhChannel::kZposition: pos_channels.select(1, 2).copy_(v), has_position = true; break;
        case BvhChannel::kXrotation: R = torch::matmul(R, axis_rotation(v * kDeg, 0)); break;
        case BvhChannel::kYrotation: R = torch::matmul(R, axis_rotation(v * kDeg, 1)); break;
        case BvhChannel::kZrotation: R = torch::matmul(R, axis_rotation(v * kDeg, 2)); break;
      }
    }
    local[j] = R.contiguous();
    auto t = has_position ? pos_channels : offset;
    if (jt.parent < 0) {
      global[j] = local[j];
      position[j] = t.contiguous();
    } else {
      global[j] = torch::matmul(global[jt.parent], local[j]);
      position[j] = position[jt.parent] + torch::matmul(global[jt.parent], t.unsqueeze(-1)).squeeze(-1);
    }
  }
  return {torch::stack(local, 1), torch::stack(global, 1), torch::stack(position, 1)};
}

}  // namespace skelformer
