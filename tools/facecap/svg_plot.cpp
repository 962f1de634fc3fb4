// SVG time-series panels for the host commands.
#include "svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "outputs.hpp"

namespace facecap::tools {
namespace {

constexpr double kLeft = 80, kRight = 110, kTitleRow = 22, kAxisRow = 30, kTop = 34;

std::string escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '&': out += "&amp;"; break;
            case '\'': out += "&apos;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string number(double v) {
    char buf[32];
    if (v != 0 && (std::fabs(v) < 1e-3 || std::fabs(v) >= 1e5)) std::snprintf(buf, sizeof buf, "%.2g", v);
    else std::snprintf(buf, sizeof buf, "%.4g", std::fabs(v) < 1e-12 ? 0.0 : v);
    return buf;
}

struct Range {
    double lo = 1e300, hi = -1e300;
};

Range value_range(const PlotPanel& p) {
    Range r;
    if (!p.levels.empty()) return {-0.5, static_cast<double>(p.levels.size()) - 0.5};
    for (const auto& s : p.series)
        for (double v : s.values)
            if (std::isfinite(v)) r.lo = std::min(r.lo, v), r.hi = std::max(r.hi, v);
    for (const auto& [v, label] : p.thresholds) r.lo = std::min(r.lo, v), r.hi = std::max(r.hi, v);
    if (r.lo > r.hi) r = {0, 1};
    if (!(r.hi > r.lo)) r = {r.lo - 0.5, r.hi + 0.5};
    const double pad = 0.05 * (r.hi - r.lo);
    return {r.lo - pad, r.hi + pad};
}

class Panel {
public:
    Panel(std::FILE* f, double x0, double y0, double w, double h, Range r, std::size_t frames)
        : f_(f), x0_(x0), y0_(y0), w_(w), h_(h), r_(r), frames_(std::max<std::size_t>(frames, 2)) {}
    double x(double frame) const { return x0_ + w_ * frame / static_cast<double>(frames_ - 1); }
    double y(double v) const { return y0_ + h_ - h_ * (v - r_.lo) / (r_.hi - r_.lo); }

    void frame_and_y_ticks(const PlotPanel& p) const {
        std::fprintf(f_, "<rect class='plot-area' x='%.1f' y='%.1f' width='%.1f' height='%.1f' fill='#fff' stroke='#444'/>\n",
                     x0_, y0_, w_, h_);
        std::vector<std::pair<double, std::string>> ticks;
        if (!p.levels.empty())
            for (std::size_t i = 0; i < p.levels.size(); ++i) ticks.emplace_back(static_cast<double>(i), p.levels[i]);
        else
            for (double t : nice_ticks(r_.lo, r_.hi, 4)) ticks.emplace_back(t, number(t));
        for (const auto& [v, label] : ticks) {
            std::fprintf(f_, "<line x1='%.1f' x2='%.1f' y1='%.1f' y2='%.1f' stroke='#eee'/>\n", x0_, x0_ + w_, y(v), y(v));
            std::fprintf(f_, "<line x1='%.1f' x2='%.1f' y1='%.1f' y2='%.1f' stroke='#444'/>\n", x0_ - 4, x0_, y(v), y(v));
            std::fprintf(f_, "<text class='tick' x='%.1f' y='%.1f' font-size='10' text-anchor='end'>%s</text>\n", x0_ - 6,
                         y(v) + 3.5, escape(label).c_str());
        }
    }

    void time_ticks(double fps) const {
        const double seconds = static_cast<double>(frames_ - 1) / fps;
        for (double t : nice_ticks(0, seconds, 10)) {
            if (t < 0 || t > seconds + 1e-9) continue;
            const double px = x(t * fps);
            std::fprintf(f_, "<line x1='%.1f' x2='%.1f' y1='%.1f' y2='%.1f' stroke='#444'/>\n", px, px, y0_ + h_,
                         y0_ + h_ + 4);
            std::fprintf(f_, "<text class='tick' x='%.1f' y='%.1f' font-size='10' text-anchor='middle'>%s</text>\n", px,
                         y0_ + h_ + 15, number(t).c_str());
        }
        std::fprintf(f_, "<text class='axis-label' x='%.1f' y='%.1f' font-size='10' text-anchor='start'>time (s)</text>\n",
                     x0_ + w_ + 6, y0_ + h_ + 15);
    }

    void curve(const PlotSeries& s, bool steps) const {
        std::string pts;
        auto flush = [&] {
            if (!pts.empty())
                std::fprintf(f_, "<polyline fill='none' stroke='%s' stroke-width='1.2' points='%s'/>\n", s.colour.c_str(),
                             pts.c_str());
            pts.clear();
        };
        char buf[64];
        double last_py = 0;
        for (std::size_t i = 0; i < s.values.size(); ++i) {
            const double v = s.values[i];
            if (!std::isfinite(v)) {
                flush();
                continue;
            }
            const double px = x(static_cast<double>(i)), py = y(std::clamp(v, r_.lo, r_.hi));
            if (steps && !pts.empty()) {  // hold the previous level up to this frame
                std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px, last_py);
                pts += buf;
            }
            std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px, py);
            pts += buf;
            last_py = py;
        }
        flush();
    }

    // Dashed lines; their labels right of the plot area, pushed apart when the lines are close.
    void thresholds(std::vector<std::pair<double, std::string>> t) const {
        std::sort(t.begin(), t.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
        double last = -1e9;
        for (const auto& [v, label] : t) {
            std::fprintf(f_, "<line x1='%.1f' x2='%.1f' y1='%.1f' y2='%.1f' stroke='#c60' stroke-dasharray='5,3'/>\n", x0_,
                         x0_ + w_, y(v), y(v));
            const double ly = std::max(y(v) + 3.5, last + 11);
            last = ly;
            std::fprintf(f_, "<text class='threshold' x='%.1f' y='%.1f' font-size='10' fill='#c60'>%s</text>\n",
                         x0_ + w_ + 6, ly, escape(label).c_str());
        }
    }

private:
    std::FILE* f_;
    double x0_, y0_, w_, h_;
    Range r_;
    std::size_t frames_;
};

// Title at the left of the panel's title row, legend entries right-aligned after it.
void title_row(std::FILE* f, const PlotPanel& p, double x0, double x1, double y) {
    const std::string title = p.unit.empty() ? p.name : p.name + " (" + p.unit + ")";
    std::fprintf(f, "<text class='panel-title' x='%.1f' y='%.1f' font-size='12' font-weight='bold'>%s</text>\n", x0, y,
                 escape(title).c_str());
    double right = x1;
    for (auto it = p.series.rbegin(); it != p.series.rend(); ++it) {
        if (it->label.empty()) continue;
        std::fprintf(f, "<text class='legend' x='%.1f' y='%.1f' font-size='11' text-anchor='end' fill='%s'>%s</text>\n",
                     right, y, it->colour.c_str(), escape(it->label).c_str());
        right -= 7.0 * static_cast<double>(it->label.size()) + 16;
    }
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int count) {
    if (!(hi > lo) || count < 1) return {lo};
    const double raw = (hi - lo) / count;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    double step = mag;
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * mag >= raw) {
            step = m * mag;
            break;
        }
    std::vector<double> t;
    for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) t.push_back(std::fabs(v) < 1e-12 * step ? 0 : v);
    return t;
}

void write_svg_plot(const std::string& path, const PlotLayout& layout, const std::vector<PlotPanel>& panels) {
    std::size_t frames = 0;
    for (const auto& p : panels)
        for (const auto& s : p.series) frames = std::max(frames, s.values.size());
    const double step = kTitleRow + layout.panel_height + kAxisRow;
    const double height = kTop + step * static_cast<double>(panels.size()) + 6;
    std::FILE* f = open_for_write(path);
    std::fprintf(f,
                 "<svg xmlns='http://www.w3.org/2000/svg' width='%.0f' height='%.0f' viewBox='0 0 %.0f %.0f' "
                 "font-family='sans-serif'>\n<rect width='100%%' height='100%%' fill='#fafafa'/>\n",
                 layout.width, height, layout.width, height);
    std::fprintf(f, "<text class='plot-title' x='%.1f' y='22' font-size='15' font-weight='bold'>%s</text>\n", kLeft,
                 escape(layout.title).c_str());
    const double w = layout.width - kLeft - kRight;
    for (std::size_t k = 0; k < panels.size(); ++k) {
        const PlotPanel& p = panels[k];
        const double top = kTop + step * static_cast<double>(k);
        title_row(f, p, kLeft, kLeft + w, top + 15);
        const Panel panel(f, kLeft, top + kTitleRow, w, layout.panel_height, value_range(p), frames);
        panel.frame_and_y_ticks(p);
        panel.thresholds(p.thresholds);
        for (const auto& s : p.series) panel.curve(s, !p.levels.empty());
        panel.time_ticks(layout.fps);
    }
    std::fprintf(f, "</svg>\n");
    if (std::fclose(f) != 0) throw std::runtime_error(path + ": write failed");
}

}  // namespace facecap::tools
