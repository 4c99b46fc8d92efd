// OpenCV FileStorage calibration, YAML or XML (io/calibration_io.h read_calibration_opencv). An input that
// starts with '<' is written as calib.xml, any other as calib.yml.
#include "fuzz_target.h"
#include "skelformer/io/calibration_io.h"

SF_FUZZ_TARGET(calibration_opencv) {
  const bool xml = in.size > 0 && in.data[0] == '<';
  const std::string path =
      skelformer::fuzz::write_file(skelformer::fuzz::fresh_dir(), xml ? "calib.xml" : "calib.yml", in.text());
  skelformer::fuzz::expect_clean(path, [&] { (void)skelformer::read_calibration(path); });
}
