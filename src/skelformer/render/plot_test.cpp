// Line charts on small synthetic series: data points at the pixels the frame maps them to, gaps, nice ticks,
// the legend keeping clear of the curves, the bitmap font, validation and PNG output.
#include "skelformer/render/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

using Rgb = std::array<uint8_t, 3>;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

bool has_color(const Image& im, int x, int y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= im.width || y >= im.height) return false;
  const uint8_t* p = im.at(x, y);
  return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}

int count_color(const Image& im, const Rgb& c) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) n += has_color(im, x, y, c);
  return n;
}

PlotSeries series(std::vector<double> x, std::vector<double> y, Rgb color = {0, 0, 0}, std::string label = "") {
  PlotSeries s;
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = color;
  s.label = std::move(label);
  return s;
}

TEST(LinePlot, DataPointsLandWhereTheFrameMapsThem) {
  LinePlot p;
  p.title = "t";
  p.x_label = "batch";
  p.y_label = "ms";
  const Rgb red{200, 30, 30};
  p.series = {series({0, 1, 2, 3}, {1, 4, 2, 3}, red)};
  const PlotFrame f = line_plot_frame(p, 400, 300);
  const Image im = render_line_plot(p, 400, 300);
  ASSERT_EQ(im.width, 400);
  ASSERT_EQ(im.height, 300);
  EXPECT_LE(f.x_min, 0.0);
  EXPECT_GE(f.x_max, 3.0);
  EXPECT_EQ(f.y_min, 0.0);  // y_from_zero
  EXPECT_GE(f.y_max, 4.0);
  EXPECT_LT(f.left, f.right);
  EXPECT_LT(f.top, f.bottom);
  for (size_t j = 0; j < 4; ++j) {
    const int x = f.px(p.series[0].x[j]), y = f.py(p.series[0].y[j]);
    EXPECT_TRUE(f.left <= x && x <= f.right && f.top <= y && y <= f.bottom) << j;
    EXPECT_TRUE(has_color(im, x, y, red)) << "point " << j << " at " << x << "," << y;
  }
  // The highest point is above the lowest, the last one right of the first (image y grows downwards).
  EXPECT_LT(f.py(4), f.py(1));
  EXPECT_GT(f.px(3), f.px(0));
  // Away from the data the plot area is background or grid, never the series colour.
  EXPECT_FALSE(has_color(im, f.px(0.5), f.py(3.9), red));
}

TEST(LinePlot, PaletteGivesAutoColouredSeriesDistinctColours) {
  LinePlot p;
  p.series = {series({0, 1}, {1, 1}), series({0, 1}, {2, 2})};
  const PlotFrame f = line_plot_frame(p, 300, 200);
  const Image im = render_line_plot(p, 300, 200);
  const uint8_t* a = im.at(f.px(1), f.py(1));
  const uint8_t* b = im.at(f.px(1), f.py(2));
  EXPECT_FALSE(a[0] == b[0] && a[1] == b[1] && a[2] == b[2]);
  for (const uint8_t* c : {a, b}) EXPECT_FALSE(c[0] == c[1] && c[1] == c[2]) << "expected a colour, not grey";
}

TEST(LinePlot, NonFiniteYLeavesAGap) {
  const Rgb c{10, 120, 60};
  for (bool gap : {false, true}) {
    LinePlot p;
    p.series = {series({0, 1, 2}, {1, gap ? kNaN : 1.0, 1}, c)};
    p.series[0].markers = false;
    const PlotFrame f = line_plot_frame(p, 320, 200);
    const Image im = render_line_plot(p, 320, 200);
    const int y = f.py(1);
    int line_pixels = 0;
    for (int x = f.px(0) + 2; x <= f.px(2) - 2; ++x)
      for (int dy = -3; dy <= 3; ++dy) line_pixels += has_color(im, x, y + dy, c);
    if (gap)
      EXPECT_EQ(line_pixels, 0);
    else
      EXPECT_GE(line_pixels, 2 * (f.px(2) - f.px(0) - 3));  // a 2-px line all the way
  }
}

TEST(LinePlot, NiceTicksCoverTheData) {
  const std::vector<std::array<double, 2>> ranges = {{0, 1}, {0.13, 0.87}, {3, 4097}, {-2.5, 17}, {1e-3, 2e-3},
                                                     {-40, -39.2}, {5, 5}};
  for (const auto& r : ranges) {
    LinePlot p;
    p.y_from_zero = false;
    p.series = {series({r[0], r[1]}, {r[0], r[1]})};
    const PlotFrame f = line_plot_frame(p);
    for (const auto& [lo, hi, step] : {std::array<double, 3>{f.x_min, f.x_max, f.x_step},
                                      std::array<double, 3>{f.y_min, f.y_max, f.y_step}}) {
      EXPECT_GT(hi, lo);
      EXPECT_LE(lo, r[0]);
      EXPECT_GE(hi, r[1]);
      const double n = (hi - lo) / step + 1;
      EXPECT_NEAR(n, std::round(n), 1e-6);
      EXPECT_GE(std::round(n), 4) << r[0] << ".." << r[1];
      EXPECT_LE(std::round(n), 8) << r[0] << ".." << r[1];
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
      EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 || std::abs(mantissa - 5) < 1e-6)
          << step;
    }
  }
}

TEST(LinePlot, AllEqualYStillGetsARange) {
  LinePlot p;
  p.series = {series({1, 2, 3}, {7, 7, 7})};
  for (bool from_zero : {true, false}) {
    p.y_from_zero = from_zero;
    const PlotFrame f = line_plot_frame(p, 300, 200);
    EXPECT_LT(f.y_min, 7.0);
    EXPECT_GT(f.y_max, 7.0);
    EXPECT_LT(f.py(7.0), f.bottom);
    EXPECT_GT(f.py(7.0), f.top);
  }
  p.series = {series({4}, {0})};  // one point at zero: both axes degenerate
  const PlotFrame f = line_plot_frame(p, 300, 200);
  EXPECT_GT(f.x_max, f.x_min);
  EXPECT_GT(f.y_max, f.y_min);
  EXPECT_EQ(render_line_plot(p, 300, 200).width, 300);
}

TEST(LinePlot, LegendDoesNotHideTheData) {
  // A falling curve through the top-left and bottom-right corners: the legend must go elsewhere.
  const Rgb c{150, 20, 150};
  LinePlot p;
  p.series = {series({0, 1, 2, 3, 4, 5}, {10, 8, 6, 4, 2, 0}, c, "a rather long legend label")};
  const PlotFrame f = line_plot_frame(p, 400, 300);
  const Image im = render_line_plot(p, 400, 300);
  for (size_t j = 0; j < 6; ++j)
    EXPECT_TRUE(has_color(im, f.px(p.series[0].x[j]), f.py(p.series[0].y[j]), c)) << j;
  // The legend's own sample line adds colour pixels beyond the curve's.
  p.series[0].label.clear();
  EXPECT_GT(count_color(im, c), count_color(render_line_plot(p, 400, 300), c));
}

TEST(PlotText, DrawsGlyphPixelsAndNothingForSpace) {
  const Rgb black{0, 0, 0};
  Image im(40, 20);
  draw_text(im, 2, 3, " ", black);
  EXPECT_EQ(count_color(im, black), 0);
  draw_text(im, 2, 3, "A", black);
  const int n = count_color(im, black);
  EXPECT_EQ(n, 18);  // the 'A' glyph's set bits
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x)
      if (has_color(im, x, y, black)) EXPECT_TRUE(x >= 2 && x < 7 && y >= 3 && y < 10) << x << "," << y;
  Image big(40, 20);
  draw_text(big, 0, 0, "A", black, 2);
  EXPECT_EQ(count_color(big, black), 4 * n);
  // Unprintable bytes draw as '?', and text off the border is clipped.
  Image q1(20, 10), q2(20, 10), clipped(20, 10);
  draw_text(q1, 1, 1, "\x01", black);
  draw_text(q2, 1, 1, "?", black);
  EXPECT_GT(count_color(q1, black), 0);
  EXPECT_EQ(q1.rgb, q2.rgb);
  draw_text(clipped, -3, -3, "A", black);
  EXPECT_GT(count_color(clipped, black), 0);
  EXPECT_LT(count_color(clipped, black), n);
}

TEST(PlotText, TextWidthMatchesDrawText) {
  Image im(200, 40);
  for (const std::string s : {"", "x", "Hello, world", "ms / frame"})
    for (int scale : {1, 3}) {
      EXPECT_EQ(draw_text(im, 0, 0, s, {0, 0, 0}, scale), text_width(s, scale)) << s;
      EXPECT_EQ(text_width(s, scale), s.empty() ? 0 : (6 * static_cast<int>(s.size()) - 1) * scale);
    }
  EXPECT_THROW(text_width("a", 0), Error);
  EXPECT_THROW(draw_text(im, 0, 0, "a", {0, 0, 0}, 0), Error);
}

TEST(LinePlot, BadInputThrows) {
  LinePlot ok;
  ok.series = {series({0, 1}, {1, 2})};
  EXPECT_NO_THROW(render_line_plot(ok, 200, 150));
  EXPECT_THROW(render_line_plot(ok, 199, 150), Error);
  EXPECT_THROW(render_line_plot(ok, 200, 149), Error);
  LinePlot mismatched;
  mismatched.series = {series({0, 1, 2}, {1, 2})};
  EXPECT_THROW(render_line_plot(mismatched), Error);
  try {
    render_line_plot(mismatched);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 x values but 2 y values"), std::string::npos) << e.what();
  }
  LinePlot no_finite;
  no_finite.series = {series({0, 1}, {kNaN, std::numeric_limits<double>::infinity()}), series({}, {})};
  EXPECT_THROW(render_line_plot(no_finite), Error);
  EXPECT_THROW(render_line_plot(LinePlot{}), Error);
  LinePlot bad_x;
  bad_x.series = {series({0, kNaN}, {1, 2})};
  EXPECT_THROW(render_line_plot(bad_x), Error);
  EXPECT_THROW(render_line_plots({}), Error);
}

TEST(LinePlot, PlotsSideBySideAndPngOutput) {
  LinePlot timing;
  timing.title = "Solve time";
  timing.x_label = "frames";
  timing.y_label = "ms per frame";
  timing.series = {series({1, 64, 256, 1024, 4096}, {9.5, 3.1, 1.9, 1.4, 1.3}, {0, 0, 0}, "CPU, 2 threads"),
                   series({1, 64, 256, 1024, 4096}, {6.0, 1.2, kNaN, 0.4, 0.35}, {0, 0, 0}, "GPU (gap at 256)")};
  LinePlot flat;
  flat.title = "Flat curve";
  flat.x_label = "iteration";
  flat.y_label = "loss";
  flat.y_from_zero = false;
  flat.series = {series({0, 1, 2, 3, 4}, {0.25, 0.25, 0.25, 0.25, 0.25}, {0, 0, 0}, "constant")};
  const Image im = render_line_plots({timing, flat});
  EXPECT_EQ(im.width, 2 * 640);
  EXPECT_EQ(im.height, 420);
  EXPECT_EQ(render_line_plots({timing, flat, timing}, 300, 200).width, 900);
  const std::string png = encode_png(im);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // A sample to look at.
  write_png(im, (std::filesystem::temp_directory_path() / "plot_sample.png").string());
}

}  // namespace
}  // namespace skelformer
