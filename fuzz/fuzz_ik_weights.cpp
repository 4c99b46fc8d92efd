// SkelFormer IK weights file (ik/weights.h load_skelformer_weights): a LibTorch archive with the options JSON,
// metadata and the network's tensors.
#include "fuzz_target.h"
#include "skelformer/ik/weights.h"

SF_FUZZ_TARGET(ik_weights) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "weights.pt", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::load_skelformer_weights(path); });
}
