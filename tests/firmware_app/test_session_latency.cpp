// LatencyStats: nearest-rank quantiles against a sorted copy of the samples, bins, overflow and memory.
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "facecap/session/latency.hpp"

using facecap::session::LatencyStats;

namespace {

// Exact nearest-rank order statistic, truncated to the 0.01 ms bin (what LatencyStats promises).
// p = permille / 1000; the rank is computed in integers: the smallest k with k >= p n.
double reference_ms(std::vector<std::int64_t> v, std::size_t permille) {
    std::sort(v.begin(), v.end());
    std::size_t k = (permille * v.size() + 999) / 1000;
    k = std::clamp<std::size_t>(k, 1, v.size());
    std::int64_t x = std::max<std::int64_t>(v[k - 1], 0);
    if (x >= LatencyStats::kRangeNs) return static_cast<double>(v.back()) / 1e6;
    return static_cast<double>(x / LatencyStats::kBinNs * LatencyStats::kBinNs) / 1e6;
}

}  // namespace

TEST(LatencyStats, EmptyIsNaN) {
    LatencyStats s;
    EXPECT_EQ(s.count(), 0u);
    EXPECT_TRUE(std::isnan(s.p50_ms()));
    EXPECT_TRUE(std::isnan(s.p99_ms()));
    EXPECT_TRUE(std::isnan(s.max_ms()));
}

TEST(LatencyStats, SmallExactSets) {
    LatencyStats s;
    for (std::int64_t ms : {5, 1, 4, 2, 3}) s.add_ns(ms * 1'000'000);
    EXPECT_DOUBLE_EQ(s.p50_ms(), 3.0);  // rank ceil(2.5) = 3
    EXPECT_DOUBLE_EQ(s.p99_ms(), 5.0);  // rank ceil(4.95) = 5
    EXPECT_DOUBLE_EQ(s.quantile_ms(0.0), 1.0);
    EXPECT_DOUBLE_EQ(s.quantile_ms(0.2), 1.0);   // rank 1 exactly
    EXPECT_DOUBLE_EQ(s.quantile_ms(0.21), 2.0);  // rank 2
    EXPECT_DOUBLE_EQ(s.mean_ms(), 3.0);
    EXPECT_DOUBLE_EQ(s.max_ms(), 5.0);

    // 100 samples 1..100 ms: p99 is the 99th, not the 100th (0.99 * 100 must not round up).
    LatencyStats h;
    for (int i = 1; i <= 100; ++i) h.add_ns(i * 1'000'000LL);
    EXPECT_DOUBLE_EQ(h.p99_ms(), 99.0);
    EXPECT_DOUBLE_EQ(h.p50_ms(), 50.0);
    EXPECT_DOUBLE_EQ(h.quantile_ms(0.07), 7.0);  // 0.07 * 100 = 7.000000000000001 in doubles
}

TEST(LatencyStats, ResolutionIsTenMicrosecondsTruncated) {
    LatencyStats s;
    s.add_ns(12'349'999);  // 12.349999 ms -> bin 12.34
    EXPECT_DOUBLE_EQ(s.p50_ms(), 12.34);
    s.clear();
    s.add_ns(9'999);  // below one bin
    EXPECT_DOUBLE_EQ(s.p50_ms(), 0.0);
    s.add_ns(-5);  // a clock mismatch counts as 0
    EXPECT_DOUBLE_EQ(s.quantile_ms(0.0), 0.0);
    EXPECT_EQ(s.count(), 2u);
}

TEST(LatencyStats, OverflowReportsTheLargestSample) {
    LatencyStats s;
    for (int i = 0; i < 98; ++i) s.add_ns(10'000'000);
    s.add_ns(1'500'000'000);
    s.add_ns(2'345'678'901);
    EXPECT_DOUBLE_EQ(s.p50_ms(), 10.0);
    EXPECT_DOUBLE_EQ(s.p99_ms(), 2345.678901);  // rank 99 lies in the overflow bin
    EXPECT_DOUBLE_EQ(s.max_ms(), 2345.678901);
}

TEST(LatencyStats, MatchesSortedReferenceOnRandomData) {
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 20; ++trial) {
        LatencyStats s;
        std::vector<std::int64_t> v;
        std::size_t n = 1 + rng() % 5000;
        std::lognormal_distribution<double> dist(std::log(15e6), 0.6 + 0.1 * trial);
        for (std::size_t i = 0; i < n; ++i) {
            auto x = static_cast<std::int64_t>(dist(rng));
            if (trial % 5 == 4 && i % 97 == 0)
                x = 1'000'000'000 + static_cast<std::int64_t>(rng() % 1'000'000'000);
            v.push_back(x);
            s.add_ns(x);
        }
        for (std::size_t permille : {0, 10, 500, 900, 990, 999, 1000}) {
            SCOPED_TRACE("trial " + std::to_string(trial) + " permille " + std::to_string(permille));
            EXPECT_DOUBLE_EQ(s.quantile_ms(static_cast<double>(permille) / 1000.0),
                             reference_ms(v, permille));
        }
        EXPECT_DOUBLE_EQ(s.max_ms(), static_cast<double>(*std::max_element(v.begin(), v.end())) / 1e6);
    }
}
