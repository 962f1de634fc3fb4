// Stacked time-series plots as SVG (eval --svg, plot): a panel per quantity with its name and unit above the plot
// area, y ticks with values, a time axis with ticks in seconds under every panel, optional threshold lines and
// a legend. Text never overlaps the curves or other text: titles and legends sit in their own row, tick labels
// outside the plot area.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace facecap::tools {

struct PlotSeries {
    std::string label;           // legend entry ("" for none)
    std::string colour;          // CSS colour
    std::vector<double> values;  // one per frame; NaN leaves a gap (a frame without a value)
};

struct PlotPanel {
    std::string name, unit;                                // title "name (unit)"
    std::vector<PlotSeries> series;
    std::vector<std::pair<double, std::string>> thresholds;  // dashed lines with their labels
    std::vector<std::string> levels;  // non-empty: a step plot of the integer values 0..n-1, ticks named by these
};

struct PlotLayout {
    double width = 960, panel_height = 110;
    double fps = 25;  // frames per second of the time axis (the values are per frame)
    std::string title;
};

// Nice tick positions (1, 2, 5 x 10^k steps) covering [lo, hi], about `count` of them.
std::vector<double> nice_ticks(double lo, double hi, int count);

// Writes the panels to `path` (throws naming it when it cannot be written).
void write_svg_plot(const std::string& path, const PlotLayout& layout, const std::vector<PlotPanel>& panels);

}  // namespace facecap::tools
