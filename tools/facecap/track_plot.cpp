// params.csv as columns, and the plot panels of a tracking output.
#include "track_plot.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace facecap::tools {

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> f;
    std::string cur;
    std::stringstream ss(line);
    while (std::getline(ss, cur, ',')) f.push_back(cur);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    return f;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double field(const std::string& s, const std::string& where) {
    if (s.empty()) return kNaN;
    try {
        std::size_t used = 0;
        const double v = std::stod(s, &used);
        if (used == s.size()) return v;
    } catch (const std::exception&) {
    }
    throw std::runtime_error(where + ": '" + s + "' is not a number");
}

}  // namespace

TrackTable read_track_table(const std::filesystem::path& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error(path.string() + ": cannot open");
    std::string line;
    std::getline(f, line);
    const auto header = split_csv(line);
    // image,state,view,rx..ty,AUs...,residual,iterations
    if (header.size() < 11 || header[0] != "image" || header[1] != "state" || header[2] != "view" ||
        header[3] != "rx" || header[header.size() - 2] != "residual")
        throw std::runtime_error(path.string() + ":1: expected the header image,state,view,rx,...,residual,iterations");
    TrackTable t;
    t.names.assign(header.begin() + 3, header.end() - 2);
    t.params.resize(t.names.size());
    for (int ln = 2; std::getline(f, line); ++ln) {
        if (line.empty()) continue;
        const auto fields = split_csv(line);
        const std::string where = path.string() + ":" + std::to_string(ln);
        if (fields.size() != header.size())
            throw std::runtime_error(where + ": " + std::to_string(fields.size()) + " fields, the header has " +
                                     std::to_string(header.size()));
        t.stems.push_back(fields[0]);
        t.states.push_back(fields[1]);
        t.view.push_back(field(fields[2], where + " view"));
        for (std::size_t k = 0; k < t.names.size(); ++k) t.params[k].push_back(field(fields[3 + k], where + " " + t.names[k]));
        t.residual.push_back(field(fields[header.size() - 2], where + " residual"));
    }
    if (t.stems.empty()) throw std::runtime_error(path.string() + ": no frames");
    return t;
}

std::string parameter_unit(const std::string& name) {
    if (name == "rx" || name == "ry" || name == "rz") return "deg";
    if (name == "tx" || name == "ty") return "px";
    if (name == "scale") return "px per model unit";
    return "";
}

std::vector<PlotPanel> track_panels(const TrackTable& t, const std::vector<std::vector<double>>& smoothed) {
    std::vector<PlotPanel> panels;
    for (std::size_t k = 0; k < t.names.size(); ++k) {
        PlotPanel p;
        p.name = t.names[k];
        p.unit = parameter_unit(t.names[k]);
        if (p.unit.empty()) p.unit = "AU, unit-less";
        p.series.push_back({smoothed.empty() ? "" : "tracked", smoothed.empty() ? "#1f5fa8" : "#999", t.params[k]});
        if (!smoothed.empty()) p.series.push_back({"moving average", "#c00", smoothed[k]});
        panels.push_back(std::move(p));
    }
    panels.push_back({"residual", "texture error, unit-less", {{"", "#555", t.residual}}, {}, {}});
    PlotPanel state{"state", "", {}, {}, {"error", "lost", "recovering", "tracking"}};
    std::vector<double> level;
    for (const auto& s : t.states) {
        double v = 0;
        for (std::size_t i = 0; i < state.levels.size(); ++i)
            if (s == state.levels[i]) v = static_cast<double>(i);
        level.push_back(v);
    }
    state.series.push_back({"", "#2a7", level});
    panels.push_back(std::move(state));
    panels.push_back({"view", "index into the bundle's views", {{"", "#85a", t.view}}, {}, {}});
    return panels;
}

}  // namespace facecap::tools
