// EasyMocap intri.yml + extri.yml (io/calibration_io.h read_calibration on the folder). The input holds both
// files, intri first, separated by a line "#extri".
#include "fuzz_target.h"
#include "skelformer/io/calibration_io.h"

SF_FUZZ_TARGET(calibration_easymocap) {
  const std::string dir = skelformer::fuzz::fresh_dir();
  auto parts = skelformer::fuzz::split_parts(in.text(), "\n#extri\n", 2);
  skelformer::fuzz::write_file(dir, "calib/intri.yml", parts[0]);
  skelformer::fuzz::write_file(dir, "calib/extri.yml", parts.size() > 1 ? parts[1] : std::string_view());
  const std::string folder = dir + "/calib";
  skelformer::fuzz::expect_clean(folder, [&] { (void)skelformer::read_calibration(folder); });
}
