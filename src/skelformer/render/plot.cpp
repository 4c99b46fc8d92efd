// Line charts and the built-in bitmap font; see plot.h.
#include "skelformer/render/plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "skelformer/core/check.h"

namespace skelformer {
namespace {

using Rgb = std::array<uint8_t, 3>;

// 5x7 glyphs for ASCII 32..126, one byte per row from the top; bit 4 is the leftmost column.
constexpr uint8_t kFont[95][7] = {
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00},  // ' '
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04},  // !
    {0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00, 0x00},  // "
    {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A},  // #
    {0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04},  // $
    {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03},  // %
    {0x08, 0x14, 0x14, 0x08, 0x15, 0x12, 0x0D},  // &
    {0x04, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00},  // '
    {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02},  // (
    {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08},  // )
    {0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00},  // *
    {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00},  // +
    {0x00, 0x00, 0x00, 0x00, 0x04, 0x04, 0x08},  // ,
    {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00},  // -
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C},  // .
    {0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10},  // /
    {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E},  // 0
    {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},  // 1
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F},  // 2
    {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E},  // 3
    {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02},  // 4
    {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},  // 5
    {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E},  // 6
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},  // 7
    {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E},  // 8
    {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C},  // 9
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00},  // :
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x04, 0x08},  // ;
    {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02},  // <
    {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00},  // =
    {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08},  // >
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04},  // ?
    {0x0E, 0x11, 0x17, 0x15, 0x17, 0x10, 0x0F},  // @
    {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // A
    {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},  // B
    {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E},  // C
    {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C},  // D
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F},  // E
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},  // F
    {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F},  // G
    {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // H
    {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // I
    {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},  // J
    {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11},  // K
    {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},  // L
    {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11},  // M
    {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},  // N
    {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // O
    {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},  // P
    {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D},  // Q
    {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},  // R
    {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E},  // S
    {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // T
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // U
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},  // V
    {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A},  // W
    {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},  // X
    {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04},  // Y
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F},  // Z
    {0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E},  // [
    {0x10, 0x10, 0x08, 0x04, 0x02, 0x01, 0x01},  // backslash
    {0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E},  // ]
    {0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00},  // ^
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F},  // _
    {0x08, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00},  // `
    {0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F},  // a
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E},  // b
    {0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E},  // c
    {0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F},  // d
    {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E},  // e
    {0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08},  // f
    {0x00, 0x00, 0x0F, 0x11, 0x0F, 0x01, 0x0E},  // g
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11},  // h
    {0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E},  // i
    {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C},  // j
    {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12},  // k
    {0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // l
    {0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11},  // m
    {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11},  // n
    {0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E},  // o
    {0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10},  // p
    {0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01},  // q
    {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10},  // r
    {0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E},  // s
    {0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06},  // t
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D},  // u
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04},  // v
    {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A},  // w
    {0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11},  // x
    {0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E},  // y
    {0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F},  // z
    {0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02},  // {
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // |
    {0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08},  // }
    {0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00},  // ~
};

// Okabe & Ito's colour-blind-safe palette (yellow last: it is faint on white).
constexpr Rgb kPalette[] = {{0, 114, 178},   {213, 94, 0},   {0, 158, 115},  {204, 121, 167},
                            {230, 159, 0},   {86, 180, 233}, {240, 228, 66}};
constexpr Rgb kText{30, 30, 30}, kAxis{60, 60, 60}, kGrid{228, 228, 228}, kLegendBorder{170, 170, 170};
constexpr int kLineWidth = 2, kMarker = 5;

// Fills the inclusive rectangle [x0, x1] x [y0, y1], clipped at the image border.
void fill_rect(Image& img, int x0, int y0, int x1, int y1, const Rgb& c) {
  x0 = std::max(x0, 0), y0 = std::max(y0, 0);
  x1 = std::min(x1, img.width - 1), y1 = std::min(y1, img.height - 1);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) std::copy(c.begin(), c.end(), img.at(x, y));
}

// Bresenham's line with a square pen of `width` pixels centred on each step.
void draw_line(Image& img, int x0, int y0, int x1, int y1, const Rgb& c, int width) {
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  const int lo = -(width / 2), hi = lo + width - 1;
  for (int err = dx + dy;;) {
    fill_rect(img, x0 + lo, y0 + lo, x0 + hi, y0 + hi, c);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

// Text left to right from top-left (x, y), or, `vertical`, rotated a quarter turn anticlockwise, reading
// upwards from bottom-left (x, y).
int draw_glyphs(Image& img, int x, int y, const std::string& text, const Rgb& c, int scale, bool vertical) {
  const int width = text_width(text, scale);
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char ch = static_cast<unsigned char>(text[i]);
    const uint8_t* glyph = kFont[(ch >= 32 && ch <= 126 ? ch : '?') - 32];
    for (int r = 0; r < 7; ++r)
      for (int k = 0; k < 5; ++k) {
        if (!(glyph[r] & (0x10 >> k))) continue;
        const int gx = (static_cast<int>(i) * 6 + k) * scale, gy = r * scale;
        if (vertical)
          fill_rect(img, x + gy, y - gx - scale + 1, x + gy + scale - 1, y - gx, c);
        else
          fill_rect(img, x + gx, y + gy, x + gx + scale - 1, y + gy + scale - 1, c);
      }
  }
  return width;
}

struct Axis {
  double lo, hi, step;
};

// The smallest 1/2/5 x 10^n step whose whole-step cover of [lo, hi] has at most 7 intervals (so 4 to 8 ticks).
Axis nice_axis(double lo, double hi, const char* name) {
  if (!(hi - lo > 1e-12 * std::max(std::abs(lo), std::abs(hi)))) {
    const double d = lo == 0 ? 1.0 : 0.1 * std::abs(lo);
    lo -= d, hi += d;
  }
  SF_THROW_IF(!std::isfinite(hi - lo), "render_line_plot: the {} range [{}, {}] is too large to plot", name, lo,
              hi);
  const double base = std::pow(10.0, std::floor(std::log10((hi - lo) / 50)));
  for (int i = 0;; ++i) {
    const double step = base * std::array<double, 3>{1, 2, 5}[i % 3] * std::pow(10.0, i / 3);
    const double a = std::floor(lo / step + 1e-9) * step, b = std::ceil(hi / step - 1e-9) * step;
    if ((b - a) / step <= 7.5) return {a, b, step};
  }
}

std::vector<double> ticks(double lo, double hi, double step) {
  std::vector<double> out;
  const long n = std::lround((hi - lo) / step);
  for (long k = 0; k <= n; ++k) out.push_back(std::abs(lo + k * step) < 1e-9 * step ? 0.0 : lo + k * step);
  return out;
}

std::string tick_label(double v, double step) {
  if (step >= 1e6 || step < 1e-4) return fmt::format("{:g}", v);
  return fmt::format("{:.{}f}", v, std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))));
}

}  // namespace

int PlotFrame::px(double x) const {
  return left + static_cast<int>(std::lround((x - x_min) / (x_max - x_min) * (right - left)));
}
int PlotFrame::py(double y) const {
  return bottom - static_cast<int>(std::lround((y - y_min) / (y_max - y_min) * (bottom - top)));
}

int text_width(const std::string& text, int scale) {
  SF_THROW_IF(scale < 1, "text_width: scale must be >= 1, got {}", scale);
  return text.empty() ? 0 : (6 * static_cast<int>(text.size()) - 1) * scale;
}

int draw_text(Image& img, int x, int y, const std::string& text, std::array<uint8_t, 3> color, int scale) {
  SF_THROW_IF(scale < 1, "draw_text: scale must be >= 1, got {}", scale);
  return draw_glyphs(img, x, y, text, color, scale, false);
}

PlotFrame line_plot_frame(const LinePlot& plot, int width, int height) {
  SF_THROW_IF(width < 200 || height < 150 || width > 16384 || height > 16384,
              "render_line_plot: size {}x{} must be at least 200x150 (and at most 16384x16384)", width, height);
  const double inf = std::numeric_limits<double>::infinity();
  double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
  size_t finite = 0;
  for (size_t i = 0; i < plot.series.size(); ++i) {
    const PlotSeries& s = plot.series[i];
    SF_THROW_IF(s.x.size() != s.y.size(), "render_line_plot: series {} ('{}') has {} x values but {} y values, "
                "expected the same number", i, s.label, s.x.size(), s.y.size());
    for (size_t j = 0; j < s.x.size(); ++j) {
      SF_THROW_IF(!std::isfinite(s.x[j]), "render_line_plot: series {} ('{}') x[{}] = {}, expected a finite value",
                  i, s.label, j, s.x[j]);
      xlo = std::min(xlo, s.x[j]), xhi = std::max(xhi, s.x[j]);
      if (!std::isfinite(s.y[j])) continue;
      ylo = std::min(ylo, s.y[j]), yhi = std::max(yhi, s.y[j]);
      ++finite;
    }
  }
  SF_THROW_IF(finite == 0, "render_line_plot: the {} series have no point with a finite y, expected at least one",
              plot.series.size());
  // 5 % headroom beyond the data, except at a zero baseline.
  if (plot.y_from_zero) ylo = std::min(ylo, 0.0), yhi = std::max(yhi, 0.0);
  const double pad = 0.05 * (yhi - ylo);
  if (!plot.y_from_zero || ylo < 0) ylo -= pad;
  if (!plot.y_from_zero || yhi > 0) yhi += pad;
  const Axis ax = nice_axis(xlo, xhi, "x"), ay = nice_axis(ylo, yhi, "y");
  PlotFrame f;
  f.x_min = ax.lo, f.x_max = ax.hi, f.x_step = ax.step;
  f.y_min = ay.lo, f.y_max = ay.hi, f.y_step = ay.step;
  int label_w = 0;
  for (double v : ticks(ay.lo, ay.hi, ay.step)) label_w = std::max(label_w, text_width(tick_label(v, ay.step)));
  f.left = 8 + (plot.y_label.empty() ? 0 : 15) + label_w + 7;
  f.right = width - 1 - std::max(12, text_width(tick_label(ax.hi, ax.step)) / 2 + 4);
  f.top = plot.title.empty() ? 12 : 32;
  f.bottom = height - 1 - (plot.x_label.empty() ? 20 : 33);
  SF_THROW_IF(f.right - f.left < 40, "render_line_plot: width {} leaves no room for the plot area next to the y "
              "tick labels ({} px wide), expected a wider chart", width, label_w);
  return f;
}

Image render_line_plot(const LinePlot& plot, int width, int height) {
  const PlotFrame f = line_plot_frame(plot, width, height);
  Image img(width, height);
  const std::vector<double> xt = ticks(f.x_min, f.x_max, f.x_step), yt = ticks(f.y_min, f.y_max, f.y_step);
  // Grid, axes and tick labels.
  for (double v : xt) {
    const int x = f.px(v);
    draw_line(img, x, f.top, x, f.bottom, kGrid, 1);
    draw_line(img, x, f.bottom + 1, x, f.bottom + 4, kAxis, 1);
    const std::string s = tick_label(v, f.x_step);
    draw_text(img, x - text_width(s) / 2, f.bottom + 7, s, kText);
  }
  for (double v : yt) {
    const int y = f.py(v);
    draw_line(img, f.left, y, f.right, y, kGrid, 1);
    draw_line(img, f.left - 4, y, f.left - 1, y, kAxis, 1);
    const std::string s = tick_label(v, f.y_step);
    draw_text(img, f.left - 6 - text_width(s), y - 3, s, kText);
  }
  draw_line(img, f.left, f.top, f.left, f.bottom, kAxis, 1);
  draw_line(img, f.left, f.bottom, f.right, f.bottom, kAxis, 1);
  // Series: lines between consecutive finite points, then the markers on top.
  std::vector<Rgb> colors;
  size_t next = 0;
  for (const PlotSeries& s : plot.series)
    colors.push_back(s.color == Rgb{0, 0, 0} ? kPalette[next++ % std::size(kPalette)] : s.color);
  for (size_t i = 0; i < plot.series.size(); ++i) {
    const PlotSeries& s = plot.series[i];
    for (size_t j = 1; j < s.x.size(); ++j)
      if (std::isfinite(s.y[j - 1]) && std::isfinite(s.y[j]))
        draw_line(img, f.px(s.x[j - 1]), f.py(s.y[j - 1]), f.px(s.x[j]), f.py(s.y[j]), colors[i], kLineWidth);
    if (!s.markers) continue;
    for (size_t j = 0; j < s.x.size(); ++j)
      if (std::isfinite(s.y[j])) {
        const int x = f.px(s.x[j]), y = f.py(s.y[j]), r = kMarker / 2;
        fill_rect(img, x - r, y - r, x + r, y + r, colors[i]);
      }
  }
  // Legend of the labelled series, in the plot-area corner that covers the fewest samples of the curves.
  std::vector<size_t> entries;
  int label_w = 0;
  for (size_t i = 0; i < plot.series.size(); ++i)
    if (!plot.series[i].label.empty())
      entries.push_back(i), label_w = std::max(label_w, text_width(plot.series[i].label));
  if (!entries.empty()) {
    const int bw = 36 + label_w, bh = 7 + 12 * static_cast<int>(entries.size());
    const std::array<std::array<int, 2>, 4> corners = {{{f.left + 8, f.top + 8},
                                                        {f.right - 8 - bw, f.top + 8},
                                                        {f.left + 8, f.bottom - 8 - bh},
                                                        {f.right - 8 - bw, f.bottom - 8 - bh}}};
    std::array<int, 4> hits{};
    for (const PlotSeries& s : plot.series)
      for (size_t j = 0; j < s.x.size(); ++j) {
        if (!std::isfinite(s.y[j])) continue;
        const bool joined = j + 1 < s.x.size() && std::isfinite(s.y[j + 1]);
        for (int t = 0; t < (joined ? 16 : 1); ++t) {
          const double x = joined ? s.x[j] + (s.x[j + 1] - s.x[j]) * t / 16.0 : s.x[j];
          const double y = joined ? s.y[j] + (s.y[j + 1] - s.y[j]) * t / 16.0 : s.y[j];
          for (int c = 0; c < 4; ++c) {
            const int u = f.px(x) - corners[c][0], v = f.py(y) - corners[c][1];
            hits[c] += u >= -3 && u <= bw + 3 && v >= -3 && v <= bh + 3;
          }
        }
      }
    const auto [x0, y0] = corners[std::min_element(hits.begin(), hits.end()) - hits.begin()];
    fill_rect(img, x0, y0, x0 + bw, y0 + bh, {255, 255, 255});
    draw_line(img, x0, y0, x0 + bw, y0, kLegendBorder, 1);
    draw_line(img, x0 + bw, y0, x0 + bw, y0 + bh, kLegendBorder, 1);
    draw_line(img, x0 + bw, y0 + bh, x0, y0 + bh, kLegendBorder, 1);
    draw_line(img, x0, y0 + bh, x0, y0, kLegendBorder, 1);
    for (size_t e = 0; e < entries.size(); ++e) {
      const PlotSeries& s = plot.series[entries[e]];
      const int ty = y0 + 6 + 12 * static_cast<int>(e);
      draw_line(img, x0 + 6, ty + 3, x0 + 24, ty + 3, colors[entries[e]], kLineWidth);
      if (s.markers) fill_rect(img, x0 + 13, ty + 1, x0 + 17, ty + 5, colors[entries[e]]);
      draw_text(img, x0 + 30, ty, s.label, kText);
    }
  }
  // Axis labels and title.
  if (!plot.x_label.empty())
    draw_text(img, (f.left + f.right) / 2 - text_width(plot.x_label) / 2, f.bottom + 20, plot.x_label, kText);
  if (!plot.y_label.empty())
    draw_glyphs(img, 8, (f.top + f.bottom) / 2 + text_width(plot.y_label) / 2, plot.y_label, kText, 1, true);
  if (!plot.title.empty())
    draw_text(img, std::max(4, (width - text_width(plot.title, 2)) / 2), 8, plot.title, kText, 2);
  return img;
}

Image render_line_plots(const std::vector<LinePlot>& plots, int width, int height) {
  SF_THROW_IF(plots.empty(), "render_line_plots: no plots given, expected at least one");
  std::vector<Image> panels;
  for (const LinePlot& p : plots) panels.push_back(render_line_plot(p, width, height));
  return hstack(panels);
}

}  // namespace skelformer
