// SkelFormer IK weights file (ik/weights.h load_skelformer_weights): an npz with the options JSON, metadata and
// the network's tensors (format 2). A LibTorch archive (format 1) must be refused before LibTorch reads it. The
// LibTorch-free path reads the same file (runtime/weights_file.h) and builds its network from the arrays
// (runtime/network.h), which must take or refuse whatever the reader lets through.
#include "fuzz_target.h"
#include "skelformer/ik/weights.h"
#include "skelformer/runtime/network.h"
#include "skelformer/runtime/weights_file.h"

SF_FUZZ_TARGET(ik_weights) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "weights.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::load_skelformer_weights(path); });
  skelformer::fuzz::expect_clean(path, [&] {
    const skelformer::WeightsFile w = skelformer::read_weights_file(path);
    const skelformer::runtime::Network net(w.meta.options, w.meta.parents, w.arrays, path);
  });
}
