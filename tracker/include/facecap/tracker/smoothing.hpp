// Post-processing of tracked parameters (thesis 5.2): centred moving average offline, causal average live.
#pragma once

#include <deque>
#include <vector>

#include <Eigen/Core>

namespace facecap::tracker {

// Default spans per parameter of p' = [rx, ry, rz, scale, tx, ty, alpha...]: scale gets the largest span
// (the thesis found scaling the noisiest), rotations and translations 5, AUs 3. Spans are odd.
std::vector<int> default_spans(int dims);

// Centred moving average with per-parameter spans; near the ends the window shrinks symmetrically.
// Frames with valid[i] == false (no fit) are skipped as inputs and left unchanged.
std::vector<Eigen::VectorXd> smooth_offline(const std::vector<Eigen::VectorXd>& params, const std::vector<int>& spans,
                                            const std::vector<bool>& valid = {});

// Causal moving average over the last span frames of each parameter: output lag (span - 1) / 2 frames.
class LiveSmoother {
public:
    explicit LiveSmoother(std::vector<int> spans);
    Eigen::VectorXd push(const Eigen::VectorXd& p);
    void reset();
    // Lag of parameter k in frames.
    double lag_frames(int k) const { return (spans_[static_cast<std::size_t>(k)] - 1) / 2.0; }

private:
    std::vector<int> spans_;
    std::deque<Eigen::VectorXd> history_;
};

}  // namespace facecap::tracker
