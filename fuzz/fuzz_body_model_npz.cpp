// SMPL-family body model npz: SMPL, SMPL+H, SMPL-X or the project's own (io/body_model_io.h read_body_model_npz).
#include "fuzz_target.h"
#include "skelformer/io/body_model_io.h"

SF_FUZZ_TARGET(body_model_npz) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "model.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_body_model_npz(path); });
}
