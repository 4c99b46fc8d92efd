#include "skelformer/keypoints/keypoints2d.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skelformer/core/check.h"
#include "skelformer/keypoints/keypoints3d.h"
#include "skelformer/keypoints/layout.h"

namespace skelformer {

void MultiViewKeypoints2D::resize(int64_t c, int64_t f, int64_t p, int64_t k) {
  SF_THROW_IF(c < 0 || f < 0 || p < 0 || k < 0, "2D keypoints: negative size [{}, {}, {}, {}]", c, f, p, k);
  camera_names.resize(c);
  frames = f;
  persons = p;
  num_keypoints = k;
  data.assign(static_cast<size_t>(c * f * p * k * 3), 0.f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < data.size(); i += 3) data[i] = data[i + 1] = nan;
  person_ids.assign(static_cast<size_t>(c * f * p), -1);
}

bool MultiViewKeypoints2D::person_present(int64_t c, int64_t f, int64_t p) const {
  for (int64_t k = 0; k < num_keypoints; ++k)
    if (at(c, f, p, k)[2] > 0.f) return true;
  return false;
}

void MultiViewKeypoints2D::validate(const std::string& what) const {
  const int64_t n = cameras() * frames * persons * num_keypoints;
  SF_THROW_IF(static_cast<int64_t>(data.size()) != 3 * n, "{}: 2D keypoints hold {} values, expected [C={}, F={}, P={}, K={}, 3]",
              what, data.size(), cameras(), frames, persons, num_keypoints);
  SF_THROW_IF(static_cast<int64_t>(person_ids.size()) != cameras() * frames * persons,
              "{}: person ids hold {} values, expected [C={}, F={}, P={}]", what, person_ids.size(), cameras(), frames,
              persons);
  for (int64_t i = 0; i < n; ++i) {
    const float s = data[3 * i + 2];
    SF_THROW_IF(!(s >= 0.f && s <= 1.f), "{}: score {} of keypoint {} is outside [0, 1]", what, s, i % num_keypoints);
    SF_THROW_IF(s > 0.f && !(std::isfinite(data[3 * i]) && std::isfinite(data[3 * i + 1])),
                "{}: keypoint {} has score {} but non-finite coordinates", what, i % num_keypoints, s);
  }
}

void copy_frames(const MultiViewKeypoints2D& from, int64_t from_first, MultiViewKeypoints2D& to, int64_t to_first,
                 int64_t count) {
  SF_THROW_IF(from.cameras() != to.cameras() || from.persons != to.persons || from.num_keypoints != to.num_keypoints,
              "2D keypoints: cannot copy frames between [C={}, P={}, K={}] and [C={}, P={}, K={}]", from.cameras(),
              from.persons, from.num_keypoints, to.cameras(), to.persons, to.num_keypoints);
  SF_THROW_IF(count < 0 || from_first < 0 || to_first < 0 || from_first + count > from.frames ||
                  to_first + count > to.frames,
              "2D keypoints: frames [{}, {}) copied to [{}, {}) of {} and {} frames", from_first, from_first + count,
              to_first, to_first + count, from.frames, to.frames);
  if (count == 0) return;
  const int64_t row = from.persons * from.num_keypoints * 3;
  for (int64_t c = 0; c < from.cameras(); ++c) {
    std::copy_n(from.data.begin() + from.offset(c, from_first, 0, 0), count * row,
                to.data.begin() + to.offset(c, to_first, 0, 0));
    std::copy_n(from.person_ids.begin() + (c * from.frames + from_first) * from.persons, count * from.persons,
                to.person_ids.begin() + (c * to.frames + to_first) * to.persons);
  }
}

MemoryKeypoints2DBlocks::MemoryKeypoints2DBlocks(MultiViewKeypoints2D keypoints) : all_(std::move(keypoints)) {
  header_ = all_;
  header_.data.clear();
  header_.person_ids.clear();
}

void MemoryKeypoints2DBlocks::read(int64_t first, int64_t count, MultiViewKeypoints2D& block) {
  block.layout = all_.layout;
  block.fps = all_.fps;
  block.camera_names = all_.camera_names;
  block.resize(all_.cameras(), count, all_.persons, all_.num_keypoints);
  copy_frames(all_, first, block, 0, count);
}

MultiViewKeypoints2D read_all_blocks(Keypoints2DBlocks& blocks, int64_t block_frames) {
  SF_THROW_IF(block_frames < 1, "2D keypoints: blocks of {} frames", block_frames);
  const MultiViewKeypoints2D& h = blocks.header();
  MultiViewKeypoints2D all = h;
  all.resize(h.cameras(), h.frames, h.persons, h.num_keypoints);
  MultiViewKeypoints2D block;
  for (int64_t first = 0; first < h.frames; first += block_frames) {
    const int64_t n = std::min(block_frames, h.frames - first);
    blocks.read(first, n, block);
    copy_frames(block, 0, all, first, n);
  }
  blocks.finish();
  return all;
}

MultiViewKeypoints2D convert_layout(const MultiViewKeypoints2D& in, const std::string& to_layout) {
  const auto map = layout_mapping(get_layout(in.layout), get_layout(to_layout));
  MultiViewKeypoints2D out;
  out.resize(in.cameras(), in.frames, in.persons, static_cast<int64_t>(map.size()));
  out.layout = to_layout;
  out.fps = in.fps;
  out.camera_names = in.camera_names;
  out.person_ids = in.person_ids;
  for (int64_t c = 0; c < in.cameras(); ++c)
    for (int64_t f = 0; f < in.frames; ++f)
      for (int64_t p = 0; p < in.persons; ++p)
        for (size_t k = 0; k < map.size(); ++k) {
          if (map[k] < 0) continue;
          const float* s = in.at(c, f, p, map[k]);
          float* d = out.at(c, f, p, static_cast<int64_t>(k));
          d[0] = s[0];
          d[1] = s[1];
          d[2] = s[2];
        }
  return out;
}

void Keypoints3D::validate(const std::string& what) const {
  SF_THROW_IF(frames < 0 || num_keypoints < 0, "{}: negative frame or keypoint count", what);
  const size_t n = static_cast<size_t>(frames * num_keypoints);
  SF_THROW_IF(keypoints.size() != 3 * n, "{}: keypoints hold {} values, expected [F={}, K={}, 3]", what,
              keypoints.size(), frames, num_keypoints);
  SF_THROW_IF(confidence.size() != n, "{}: confidence holds {} values, expected [F={}, K={}]", what,
              confidence.size(), frames, num_keypoints);
  SF_THROW_IF(!reprojection_error.empty() && reprojection_error.size() != n,
              "{}: reprojection_error holds {} values, expected [F={}, K={}]", what, reprojection_error.size(),
              frames, num_keypoints);
  SF_THROW_IF(!views_used.empty() && views_used.size() != n, "{}: views_used holds {} values, expected [F={}, K={}]",
              what, views_used.size(), frames, num_keypoints);
  SF_THROW_IF(!std::isfinite(fps) || fps < 0, "{}: fps must be a finite non-negative number, got {}", what, fps);
  for (size_t i = 0; i < n; ++i) {
    const float c = confidence[i];
    SF_THROW_IF(!(c >= 0.f && c <= 1.f), "{}: confidence[frame {}, keypoint {}] = {} is outside [0, 1]", what,
                i / num_keypoints, i % num_keypoints, c);
    if (c > 0.f)
      for (int d = 0; d < 3; ++d)
        SF_THROW_IF(!std::isfinite(keypoints[3 * i + d]),
                    "{}: keypoints[frame {}, keypoint {}] is not finite although its confidence is {}", what,
                    i / num_keypoints, i % num_keypoints, c);
  }
}

std::vector<KeypointAgreement> keypoint_agreement(const MultiViewKeypoints2D& a, const MultiViewKeypoints2D& b,
                                                  double min_score) {
  SF_THROW_IF(a.layout != b.layout || a.num_keypoints != b.num_keypoints,
              "keypoint_agreement: layouts differ ('{}' with {} keypoints vs '{}' with {})", a.layout,
              a.num_keypoints, b.layout, b.num_keypoints);
  SF_THROW_IF(a.cameras() != b.cameras(), "keypoint_agreement: {} cameras vs {}", a.cameras(), b.cameras());
  std::vector<KeypointAgreement> out;
  if (a.persons == 0 || b.persons == 0) return out;
  const int64_t F = std::min(a.frames, b.frames);
  std::vector<double> d;
  for (int64_t k = 0; k < a.num_keypoints; ++k) {
    d.clear();
    for (int64_t c = 0; c < a.cameras(); ++c)
      for (int64_t f = 0; f < F; ++f) {
        const float* p = a.at(c, f, 0, k);
        const float* q = b.at(c, f, 0, k);
        if (p[2] > min_score && q[2] > min_score) d.push_back(std::hypot(p[0] - q[0], p[1] - q[1]));
      }
    if (d.empty()) continue;
    std::sort(d.begin(), d.end());
    KeypointAgreement r;
    r.keypoint = static_cast<int>(k);
    r.pairs = static_cast<int64_t>(d.size());
    r.median_px = d[d.size() / 2];
    r.p95_px = d[std::min(d.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(d.size())))];
    out.push_back(r);
  }
  return out;
}

}  // namespace skelformer
