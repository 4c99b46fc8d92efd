// Calibration .toml -> cameras (io/calibration_io.h read_calibration, which dispatches on the extension).
#include "fuzz_target.h"
#include "skelformer/io/calibration_io.h"

SF_FUZZ_TARGET(calibration_toml) {
  const std::string path = skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), "calib.toml", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_calibration(path); });
}
