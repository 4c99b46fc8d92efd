// AMASS-layout motion npz (io/motion_io.h read_amass_npz).
#include "fuzz_target.h"
#include "skelformer/io/motion_io.h"

SF_FUZZ_TARGET(amass_npz) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "motion.npz", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_amass_npz(path); });
}
