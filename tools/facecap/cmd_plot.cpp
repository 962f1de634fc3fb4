// `facecap plot`: the parameters, residual, state and view of a tracking output over time, as SVG (no ground
// truth needed: a real take gets its plot).
#include <cstdio>

#include "commands.hpp"
#include "track_plot.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;

void register_plot(CLI::App& app, std::function<int()>& action) {
    struct Options {
        std::string track, svg;
        double fps = 25;
    };
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("plot", "Plot a tracking output over time (SVG), no ground truth needed");
    c->add_option("--track", o->track, "folder written by `facecap track` (its params.csv)")->required();
    c->add_option("--svg", o->svg, "the SVG to write (default: TRACK/plot.svg)");
    c->add_option("--fps", o->fps, "frame rate of the time axis (default 25)")->check(CLI::PositiveNumber);
    c->callback([o, &action] {
        action = [o] {
            const TrackTable t = read_track_table(fs::path(o->track) / "params.csv");
            PlotLayout layout;
            layout.fps = o->fps;
            layout.title = "facecap track: " + fs::path(o->track).filename().string() + ", " +
                           std::to_string(t.stems.size()) + " frames";
            const std::string svg = o->svg.empty() ? (fs::path(o->track) / "plot.svg").string() : o->svg;
            const auto panels = track_panels(t);
            write_svg_plot(svg, layout, panels);
            std::printf("plot: wrote %s (%zu panels, %zu frames)\n", svg.c_str(), panels.size(), t.stems.size());
            return 0;
        };
    });
}

}  // namespace facecap::tools
