// Line charts for benchmark curves (timings against batch size, errors against iterations) as PNG-ready
// images, drawn on the CPU with the render module's Image and a built-in 5x7 bitmap font: no plotting library,
// no LibTorch.
//
// Pixels follow mesh_render.h: x right, y down, origin at the top-left. Axis values map linearly to the plot
// area (PlotFrame); both axes get "nice" ticks (1, 2 or 5 x 10^n, 4 to 8 of them) and span whole steps.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "skelformer/render/mesh_render.h"

namespace skelformer {

struct PlotSeries {
  std::string label;                      // legend text; the legend lists only labelled series
  std::vector<double> x, y;               // same length; x finite; a non-finite y is a gap in the line
  std::array<uint8_t, 3> color{0, 0, 0};  // all zero = the next colour of a colour-blind-safe palette
  bool markers = true;                    // small filled squares at the points
};

struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  bool y_from_zero = true;  // y axis starts at 0 (else at the data's minimum, padded)
};

/// Where a chart's plot area lies and the axis ranges it shows: value x maps to column px(x), value y to row
/// py(y); x_min / y_min at the axes (left, bottom), x_max / y_max at the far edges (right, top).
struct PlotFrame {
  int left = 0, top = 0, right = 0, bottom = 0;  // plot area, inclusive pixel bounds
  double x_min = 0, x_max = 1, x_step = 1;       // axis range and tick spacing
  double y_min = 0, y_max = 1, y_step = 1;
  int px(double x) const;
  int py(double y) const;
};

/// The frame render_line_plot uses for `plot` at this size. Throws Error for invalid input (see below).
PlotFrame line_plot_frame(const LinePlot& plot, int width = 640, int height = 420);

/// One chart: white background, axes with nice ticks and labels, light grid lines, the series as 2-px lines, a
/// legend box (top-left, or the plot-area corner it overlaps least), the title on top. Throws Error when the
/// size is below 200 x 150, a series' x and y lengths differ, an x value is not finite, or no series has a
/// finite point.
Image render_line_plot(const LinePlot& plot, int width = 640, int height = 420);
/// Charts side by side (each width x height), left to right.
Image render_line_plots(const std::vector<LinePlot>& plots, int width = 640, int height = 420);

/// Draws ASCII text (32..126; other bytes as '?') with the built-in 5x7 font at integer `scale` >= 1, top-left
/// corner at (x, y); clipped at the image border. Returns the drawn width in pixels (text_width).
int draw_text(Image& img, int x, int y, const std::string& text, std::array<uint8_t, 3> color, int scale = 1);
/// Width in pixels that draw_text would use: 6 * scale per character, less the last character's 1-column gap.
int text_width(const std::string& text, int scale = 1);

}  // namespace skelformer
