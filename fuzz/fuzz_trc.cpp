// OpenSim / Pose2Sim .trc marker file (io/trc_io.h read_trc).
#include "fuzz_target.h"
#include "skelformer/io/trc_io.h"

SF_FUZZ_TARGET(trc) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "markers.trc", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_trc(path); });
}
