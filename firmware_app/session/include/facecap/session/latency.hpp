// Per-frame latency statistics in bounded memory: a 10 us histogram up to 1 s plus an overflow bin.
#pragma once

#include <cstdint>
#include <vector>

namespace facecap::session {

// Collects latencies (capture timestamp to packet handed to the transports) and answers quantiles by the
// nearest-rank order statistic: quantile(p) is the k-th smallest sample, k = ceil(p * n) (k >= 1),
// truncated down to the bin resolution of 0.01 ms. Samples of 1 s or more land in one overflow bin; a
// quantile falling there is reported as the largest sample seen (exact). Negative latencies count as 0.
// Memory: 100,001 32-bit counters (about 400 KB), whatever the number of samples.
class LatencyStats {
  public:
    static constexpr std::int64_t kBinNs = 10'000;           // 0.01 ms
    static constexpr std::int64_t kRangeNs = 1'000'000'000;  // 1 s
    static constexpr std::size_t kBins = kRangeNs / kBinNs;  // regular bins; index kBins is the overflow

    LatencyStats();
    void add_ns(std::int64_t latency_ns);
    std::uint64_t count() const { return count_; }
    // Quantile in milliseconds for p in [0, 1]; NaN without samples.
    double quantile_ms(double p) const;
    double p50_ms() const { return quantile_ms(0.50); }
    double p99_ms() const { return quantile_ms(0.99); }
    double max_ms() const;   // exact; NaN without samples
    double mean_ms() const;  // exact up to double rounding; NaN without samples
    void clear();

  private:
    std::vector<std::uint32_t> bins_;
    std::uint64_t count_ = 0;
    std::int64_t max_ns_ = 0;
    long double sum_ns_ = 0;
};

}  // namespace facecap::session
