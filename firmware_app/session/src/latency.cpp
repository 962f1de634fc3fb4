// Per-frame latency statistics in bounded memory: a 10 us histogram up to 1 s plus an overflow bin.
#include "facecap/session/latency.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facecap::session {

LatencyStats::LatencyStats() : bins_(kBins + 1, 0) {}

void LatencyStats::add_ns(std::int64_t latency_ns) {
    latency_ns = std::max<std::int64_t>(latency_ns, 0);
    std::size_t bin = latency_ns >= kRangeNs ? kBins : static_cast<std::size_t>(latency_ns / kBinNs);
    if (bins_[bin] != std::numeric_limits<std::uint32_t>::max()) ++bins_[bin];
    max_ns_ = count_ == 0 ? latency_ns : std::max(max_ns_, latency_ns);
    sum_ns_ += static_cast<long double>(latency_ns);
    ++count_;
}

double LatencyStats::quantile_ms(double p) const {
    if (count_ == 0 || !(p >= 0.0)) return std::numeric_limits<double>::quiet_NaN();
    p = std::min(p, 1.0);
    // Nearest rank k = ceil(p n), clamped to [1, n]; the relative nudge undoes rounding such as
    // 0.07 * 100 = 7.000000000000001, which would otherwise pick the next rank.
    const double x = p * static_cast<double>(count_);
    auto rank = static_cast<std::uint64_t>(std::ceil(x - x * 1e-12));
    rank = std::clamp<std::uint64_t>(rank, 1, count_);
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < kBins; ++b) {
        seen += bins_[b];
        if (seen >= rank) return static_cast<double>(static_cast<std::int64_t>(b) * kBinNs) / 1e6;
    }
    return static_cast<double>(max_ns_) / 1e6;  // the rank lies in the overflow bin
}

double LatencyStats::max_ms() const {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    return static_cast<double>(max_ns_) / 1e6;
}

double LatencyStats::mean_ms() const {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    return static_cast<double>(sum_ns_ / static_cast<long double>(count_)) / 1e6;
}

void LatencyStats::clear() {
    std::fill(bins_.begin(), bins_.end(), 0);
    count_ = 0;
    max_ns_ = 0;
    sum_ns_ = 0;
}

}  // namespace facecap::session
