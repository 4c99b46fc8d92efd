// Multi-view, multi-person 2D keypoints: the in-memory form of the project's 2D-keypoint npz
// (`keypoints2d` [C, F, P, K, 3]) and what every 2D reader in skelformer/io produces.
//
//   data        [C, F, P, K, 3]  (x, y, score): pixels in the project convention (origin at the top-left
//                                pixel's corner, see skelformer/camera/camera.h); score in [0, 1].
//                                A missing keypoint (or a person slot a view does not fill) is (NaN, NaN, 0).
//   person_ids  [C, F, P]        the file's person id (OpenPose `person_id`, a track id), -1 when unknown or absent
//   camera_names [C], layout (a registered layout name), fps (0 = unknown)
// P is the largest number of persons any view has in any frame; slots beyond a view's count are absent.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace skelformer {

struct MultiViewKeypoints2D {
  std::string layout;
  double fps = 0.0;
  std::vector<std::string> camera_names;  // [C]
  int64_t frames = 0, persons = 0, num_keypoints = 0;
  std::vector<float> data;           // [C, F, P, K, 3]
  std::vector<int32_t> person_ids;   // [C, F, P]

  int64_t cameras() const { return static_cast<int64_t>(camera_names.size()); }
  /// Allocates C x F x P x K with every keypoint missing and every person id -1.
  void resize(int64_t cameras, int64_t frames, int64_t persons, int64_t keypoints);

  int64_t offset(int64_t c, int64_t f, int64_t p, int64_t k) const {
    return (((c * frames + f) * persons + p) * num_keypoints + k) * 3;
  }
  float* at(int64_t c, int64_t f, int64_t p, int64_t k) { return data.data() + offset(c, f, p, k); }
  const float* at(int64_t c, int64_t f, int64_t p, int64_t k) const { return data.data() + offset(c, f, p, k); }
  int32_t& person_id(int64_t c, int64_t f, int64_t p) { return person_ids[(c * frames + f) * persons + p]; }
  int32_t person_id(int64_t c, int64_t f, int64_t p) const { return person_ids[(c * frames + f) * persons + p]; }
  /// True when the person slot holds at least one keypoint with score > 0.
  bool person_present(int64_t c, int64_t f, int64_t p) const;

  /// Throws Error (naming `what`) on inconsistent sizes, scores outside [0, 1] or NaN scores, or a keypoint
  /// with score > 0 whose coordinates are not finite.
  void validate(const std::string& what) const;
};

/// Re-expresses `in` in layout `to_layout` by keypoint name; keypoints the source lacks become missing
/// (NaN, NaN, 0). Throws Error when either layout is unknown.
MultiViewKeypoints2D convert_layout(const MultiViewKeypoints2D& in, const std::string& to_layout);

/// Multi-view 2D keypoints handed out a block of frames at a time, in frame order: what the triangulation reads,
/// so that a capture too long to hold is never held (io/keypoints2d_io.h `open_keypoints2d` streams the project's
/// 2D npz from its file).
class Keypoints2DBlocks {
 public:
  virtual ~Keypoints2DBlocks() = default;
  /// layout, fps, camera_names, frames, persons and num_keypoints of the whole capture; data and person_ids empty.
  virtual const MultiViewKeypoints2D& header() const = 0;
  /// Frames [first, first + count) into `block`, a MultiViewKeypoints2D of `count` frames with the header's
  /// cameras, persons and keypoints, validated (Error naming the source and the frames). Forward only: `first` is
  /// the end of the previous block (0 at the start).
  virtual void read(int64_t first, int64_t count, MultiViewKeypoints2D& block) = 0;
  /// After the last block: the source's checks of its end (a file's CRC); Error when they fail. The blocks read
  /// are complete only once this returns.
  virtual void finish() = 0;
};

/// Keypoints held in memory, handed out a block of frames at a time (a source read whole, a test's input).
class MemoryKeypoints2DBlocks : public Keypoints2DBlocks {
 public:
  explicit MemoryKeypoints2DBlocks(MultiViewKeypoints2D keypoints);
  const MultiViewKeypoints2D& header() const override { return header_; }
  void read(int64_t first, int64_t count, MultiViewKeypoints2D& block) override;
  void finish() override {}

 private:
  MultiViewKeypoints2D all_, header_;
};

/// Copies frames [from_first, from_first + count) of `from` (keypoints and person ids) over frames
/// [to_first, to_first + count) of `to`; both must have the same cameras, persons and keypoints (else Error).
void copy_frames(const MultiViewKeypoints2D& from, int64_t from_first, MultiViewKeypoints2D& to, int64_t to_first,
                 int64_t count);

/// Every frame of `blocks`, read `block_frames` at a time, as one MultiViewKeypoints2D; calls finish().
MultiViewKeypoints2D read_all_blocks(Keypoints2DBlocks& blocks, int64_t block_frames = 256);

struct KeypointAgreement {
  int keypoint = 0;       // index in the layout
  int64_t pairs = 0;      // (camera, frame) pairs where both have the keypoint with score > min_score
  double median_px = 0, p95_px = 0;
};

/// Pixel distance per keypoint between person slot 0 of two detections of the same videos (same layout and
/// camera count; frames compared up to the shorter one). Keypoints with no pair are left out.
/// Throws Error when the layouts or camera counts differ.
std::vector<KeypointAgreement> keypoint_agreement(const MultiViewKeypoints2D& a, const MultiViewKeypoints2D& b,
                                                  double min_score);

}  // namespace skelformer
