// SkelFormer IK weights file (ik/weights.h load_skelformer_weights): an npz with the options JSON, metadata and
// the network's tensors (format 2). A LibTorch archive (format 1) must be refused before LibTorch reads it.
#include "fuzz_target.h"
#include "skelformer/ik/weights.h"

SF_FUZZ_TARGET(ik_weights) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "weights.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::load_skelformer_weights(path); });
}
