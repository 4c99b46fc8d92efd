// Benchmark helper for scripts/measure_rss.sh (not part of the build; the script compiles it): writes a video
// that repeats the input video `times` times, as Motion-JPEG in an AVI container, so `skelformer detect`'s
// memory can be measured on long captures made from the short demo trial. The input is decoded once and its
// frames kept as JPEG bytes (quality 95), not as images, so this tool's own memory does not grow with `times`;
// every tile is written from the same bytes, so every tile decodes to the same frames.
//
//   g++ -O2 -std=c++17 scripts/tile_video.cpp -o tile_video $(pkg-config --cflags --libs opencv4)
//   ./tile_video data/demo/cam01.mp4 10 /tmp/cam01_x10.avi
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s IN_VIDEO TIMES OUT.avi\n", argv[0]);
    return 2;
  }
  const int times = std::atoi(argv[2]);
  cv::VideoCapture in(argv[1]);
  if (!in.isOpened() || times < 1) {
    std::fprintf(stderr, "%s: cannot open (or TIMES < 1)\n", argv[1]);
    return 1;
  }
  const double fps = in.get(cv::CAP_PROP_FPS);
  // The input's frames once, JPEG-compressed at the quality the writer uses.
  std::vector<std::vector<uchar>> jpegs;
  cv::Mat frame;
  cv::Size size;
  while (in.read(frame) && !frame.empty()) {
    size = frame.size();
    jpegs.emplace_back();
    cv::imencode(".jpg", frame, jpegs.back(), {cv::IMWRITE_JPEG_QUALITY, 95});
  }
  cv::VideoWriter out(argv[3], cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps > 0 ? fps : 60.0, size);
  if (!out.isOpened() || jpegs.empty()) {
    std::fprintf(stderr, "%s: cannot write\n", argv[3]);
    return 1;
  }
  out.set(cv::VIDEOWRITER_PROP_QUALITY, 95);
  for (int t = 0; t < times; ++t) {
    for (const auto& j : jpegs) out.write(cv::imdecode(j, cv::IMREAD_COLOR));
    std::fprintf(stderr, "\rtile_video %s: %d/%d", argv[3], t + 1, times);
  }
  std::fprintf(stderr, "\n");
  return 0;
}
