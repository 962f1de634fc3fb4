// Moving averages of parameter tracks.
#include "facecap/tracker/smoothing.hpp"

#include <algorithm>
#include <stdexcept>

namespace facecap::tracker {

std::vector<int> default_spans(int dims) {
    std::vector<int> s(static_cast<std::size_t>(dims), 3);
    for (int k = 0; k < std::min(dims, 6); ++k) s[static_cast<std::size_t>(k)] = 5;
    if (dims > 3) s[3] = 9;
    return s;
}

std::vector<Eigen::VectorXd> smooth_offline(const std::vector<Eigen::VectorXd>& params, const std::vector<int>& spans,
                                            const std::vector<bool>& valid) {
    std::vector<Eigen::VectorXd> out = params;
    const int n = static_cast<int>(params.size());
    auto ok = [&](int i) { return valid.empty() || valid[static_cast<std::size_t>(i)]; };
    for (int i = 0; i < n; ++i) {
        if (!ok(i)) continue;
        for (Eigen::Index k = 0; k < params[static_cast<std::size_t>(i)].size(); ++k) {
            const int half = spans.at(static_cast<std::size_t>(k)) / 2;
            const int h = std::min({half, i, n - 1 - i});  // symmetric window near the ends: no lag, no bias
            double sum = 0;
            int cnt = 0;
            for (int j = i - h; j <= i + h; ++j)
                if (ok(j)) sum += params[static_cast<std::size_t>(j)][k], ++cnt;
            out[static_cast<std::size_t>(i)][k] = sum / cnt;
        }
    }
    return out;
}

LiveSmoother::LiveSmoother(std::vector<int> spans) : spans_(std::move(spans)) {
    for (int s : spans_)
        if (s < 1) throw std::invalid_argument("smoothing spans must be >= 1");
}

Eigen::VectorXd LiveSmoother::push(const Eigen::VectorXd& p) {
    const int max_span = *std::max_element(spans_.begin(), spans_.end());
    history_.push_back(p);
    while (static_cast<int>(history_.size()) > max_span) history_.pop_front();
    Eigen::VectorXd out(p.size());
    for (Eigen::Index k = 0; k < p.size(); ++k) {
        const int span = std::min<int>(spans_.at(static_cast<std::size_t>(k)), static_cast<int>(history_.size()));
        double sum = 0;
        for (int j = 0; j < span; ++j) sum += history_[history_.size() - 1 - static_cast<std::size_t>(j)][k];
        out[k] = sum / span;
    }
    return out;
}

void LiveSmoother::reset() { history_.clear(); }

}  // namespace facecap::tracker
