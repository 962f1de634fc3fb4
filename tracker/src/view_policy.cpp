// View choice per frame (thesis 4.3): the hysteresis policy and the overlap policy (docs/tracker.md,
// "Views").
#include <cmath>

#include "facecap/tracker/tracker.hpp"

namespace facecap::tracker {

const char* to_string(ViewPolicy p) {
    return p == ViewPolicy::Hysteresis ? "hysteresis" : "overlap";
}

int Tracker::overlap_neighbour(double yaw, int view) const {
    const auto& views = bundle_.views;
    const ViewSpec& own = views[static_cast<std::size_t>(view)].spec;
    int best = -1;
    for (int i = 0; i < static_cast<int>(views.size()); ++i) {
        const ViewSpec& s = views[static_cast<std::size_t>(i)].spec;
        if (i == view || yaw < s.yaw_min || yaw > s.yaw_max) continue;
        // The nearest neighbouring view (by its yaw) whose range also holds the yaw.
        if (best < 0 ||
            std::abs(s.yaw - own.yaw) < std::abs(views[static_cast<std::size_t>(best)].spec.yaw - own.yaw))
            best = i;
    }
    return best;
}

void Tracker::fit_views(const cv::Mat& frame, const FaceParams& start, int& view, TrackResult& res) {
    view = choose_view(start.pose.ry, view);
    const int other =
        config_.view_policy == ViewPolicy::Overlap ? overlap_neighbour(start.pose.ry, view) : -1;
    if (other >= 0) {
        // Inside the overlap of two views: fit both; the view farther from frontal (the "outer" one) takes
        // the frame if its own fitted yaw lies beyond the middle of the overlap, otherwise the inner one
        // does. Each view is trusted on its own side only, so no comparison of residuals between views (which
        // depends on how well each view's appearance model knows the person) is needed.
        const auto& views = bundle_.views;
        const ViewSpec& a = views[static_cast<std::size_t>(view)].spec;
        const ViewSpec& b = views[static_cast<std::size_t>(other)].spec;
        const bool a_outer = std::abs(a.yaw) > std::abs(b.yaw);
        const ViewSpec& outer = a_outer ? a : b;
        const ViewSpec& inner = a_outer ? b : a;
        // The overlap is [outer.yaw_min, inner.yaw_max] on the positive side, [inner.yaw_min, outer.yaw_max]
        // on the negative side.
        const bool positive = outer.yaw > inner.yaw;
        const double middle =
            positive ? 0.5 * (outer.yaw_min + inner.yaw_max) : 0.5 * (inner.yaw_min + outer.yaw_max);
        TrackResult& alt = view_alt_;
        fit(frame, start, view, res);
        fit(frame, start, other, alt);
        const double outer_yaw = (a_outer ? res : alt).params.pose.ry;
        const bool take_outer = positive ? outer_yaw >= middle : outer_yaw <= middle;
        const int evals = res.evaluations + alt.evaluations;
        if (take_outer != a_outer) {  // the other view's fit is the result
            res = alt;  // copy-assignment: reuses the result's storage, no allocation after warm-up
            view = other;
        }
        res.evaluations = evals;
        return;
    }
    fit(frame, start, view, res);
    const int next_view = choose_view(res.params.pose.ry, view);
    if (next_view != view) {
        // The yaw left this view's range: continue in the neighbouring view from where we are.
        const int evals = res.evaluations;
        view = next_view;
        fit(frame, res.params, view, res);
        res.evaluations += evals;
    }
}

}  // namespace facecap::tracker
