// A tracking output's params.csv as columns, and its plot panels (eval --svg, plot --track).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "svg_plot.hpp"

namespace facecap::tools {

struct TrackTable {
    std::vector<std::string> stems, states;  // per frame; state "error" for a frame that was not read
    std::vector<std::string> names;          // parameter columns: rx ry rz scale tx ty and the AUs
    std::vector<std::vector<double>> params;  // [column][frame], NaN without a fit
    std::vector<double> view, residual;       // per frame, NaN without a fit
};

// Reads OUT/params.csv of `facecap track` (or a session's params); throws naming the file and line.
TrackTable read_track_table(const std::filesystem::path& params_csv);

// The unit of a parameter column (docs/model.md): deg, px, px per model unit, or "" (unit-less AUs).
std::string parameter_unit(const std::string& name);
// The fields of one CSV line (a trailing comma gives a last empty field).
std::vector<std::string> split_csv(const std::string& line);

// Panels: every parameter (with `smoothed`, when not empty, drawn over it), then residual, state and view.
std::vector<PlotPanel> track_panels(const TrackTable& t, const std::vector<std::vector<double>>& smoothed = {});

}  // namespace facecap::tools
