// The evaluation error measure shared by the tools and the daemon.
#include "facecap/tracker/error_measure.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace facecap::tracker {

std::vector<const SemanticPoint*> scored_points(Markup markup) {
    std::vector<const SemanticPoint*> out;
    for (const auto& p : semantic_points())
        if (p.scored && markup_index(p, markup) >= 0 && p.candide3.size() == 1) out.push_back(&p);
    return out;
}

FrameScore score_frame(const Eigen::Matrix2Xd* vertices, const Landmarks& truth) {
    FrameScore s;
    const auto& table = semantic_points();
    const Eigen::Vector2d r = truth.points.at(static_cast<std::size_t>(markup_index(table[0], truth.markup)));
    const Eigen::Vector2d l = truth.points.at(static_cast<std::size_t>(markup_index(table[3], truth.markup)));
    s.interocular_px = (r - l).norm();
    if (!vertices) return s;
    if (vertices->cols() < 113) throw std::invalid_argument("score_frame: expected 113 CANDIDE-3 vertices");
    if (!(s.interocular_px > 0)) throw std::invalid_argument("score_frame: ground-truth eye corners coincide");
    s.fitted = true;
    double sum = 0;
    for (const SemanticPoint* p : scored_points(truth.markup)) {
        const Eigen::Vector2d gt = truth.points.at(static_cast<std::size_t>(markup_index(*p, truth.markup)));
        const double d = (vertices->col(p->candide3[0]) - gt).norm() / s.interocular_px;
        s.point_error.push_back(d);
        sum += d;
    }
    s.error = sum / static_cast<double>(s.point_error.size());
    return s;
}

ErrorSummary summarize(const std::vector<FrameScore>& scores) {
    ErrorSummary out;
    std::vector<double> e;
    for (const auto& s : scores) {
        ++out.frames;
        if (!s.fitted) {
            ++out.missing;
            continue;
        }
        e.push_back(s.error);
        out.over05 += s.error > 0.05;
        out.over08 += s.error > 0.08;
        out.over10 += s.error > 0.10;
    }
    if (e.empty()) return out;
    std::sort(e.begin(), e.end());
    double sum = 0;
    for (double v : e) sum += v;
    out.mean = sum / static_cast<double>(e.size());
    // Order statistics with linear interpolation between ranks.
    auto quantile = [&](double q) {
        const double pos = q * static_cast<double>(e.size() - 1);
        const std::size_t i = static_cast<std::size_t>(std::floor(pos));
        const std::size_t j = std::min(i + 1, e.size() - 1);
        return e[i] + (pos - static_cast<double>(i)) * (e[j] - e[i]);
    };
    out.median = quantile(0.5);
    out.p90 = quantile(0.9);
    out.max = e.back();
    return out;
}

}  // namespace facecap::tracker
