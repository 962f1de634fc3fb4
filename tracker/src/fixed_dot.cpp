// Integer dot products and the fast error/update formulas of the fixed-point tracker.
#include "facecap/tracker/internal/fixed_dot.hpp"

#include <cmath>
#include <limits>
#include <vector>

#if defined(__aarch64__)
#include <arm_neon.h>
#endif

namespace facecap::tracker::internal {

std::int64_t dot_i16_scalar(const std::int16_t* a, const std::int16_t* b, int n) {
    std::int64_t s = 0;
    for (int i = 0; i < n; ++i) s += static_cast<std::int32_t>(a[i]) * b[i];
    return s;
}

std::int64_t dot_i16(const std::int16_t* a, const std::int16_t* b, int n) {
#if defined(__aarch64__)
    // 8 products per step into int32 lanes, widened into int64 every step (no overflow for any n).
    int64x2_t acc = vdupq_n_s64(0);
    int i = 0;
    for (; i + 8 <= n; i += 8) {
        const int16x8_t va = vld1q_s16(a + i), vb = vld1q_s16(b + i);
        int32x4_t p = vmull_s16(vget_low_s16(va), vget_low_s16(vb));
        p = vmlal_s16(p, vget_high_s16(va), vget_high_s16(vb));  // |p| <= 2 * 2^30: fits int32
        acc = vpadalq_s32(acc, p);
    }
    std::int64_t s = vgetq_lane_s64(acc, 0) + vgetq_lane_s64(acc, 1);
    for (; i < n; ++i) s += static_cast<std::int32_t>(a[i]) * b[i];
    return s;
#else
    return dot_i16_scalar(a, b, n);
#endif
}

namespace {

struct DcStats {
    std::int64_t sum = 0;
    std::int64_t mean = 0;
    double c = 0;      // exact mean - rounded mean
    double norm2 = 0;  // ||j - mean||^2
};

DcStats centre(const std::int16_t* samples, std::int16_t* centred, int n) {
    DcStats s;
    for (int i = 0; i < n; ++i) s.sum += samples[i];
    s.mean = (s.sum + n / 2) / n;  // samples are non-negative
    std::int64_t sq = 0;
    for (int i = 0; i < n; ++i) {
        const std::int32_t d = samples[i] - static_cast<std::int32_t>(s.mean);
        centred[i] = static_cast<std::int16_t>(d);
        sq += static_cast<std::int64_t>(d) * d;
    }
    s.c = static_cast<double>(s.sum - s.mean * n) / n;
    s.norm2 = static_cast<double>(sq) - n * s.c * s.c;
    return s;
}

}  // namespace

double fast_error_and_update(const QuantizedView& q, double cx, const std::int16_t* samples, std::int16_t* centred,
                             double* dp) {
    const int n = q.pixels;
    const DcStats s = centre(samples, centred, n);
    for (int k = 0; k < q.params; ++k) dp[k] = 0;
    if (!(s.norm2 > 1e-6)) return std::numeric_limits<double>::infinity();
    const double inv = 1.0 / std::sqrt(s.norm2);
    // w . (j - mean) = scale * (q_w . d - c * sum(q_w)) for every table row w.
    auto project = [&](const QuantizedRows& t, int row) {
        const std::int64_t dot = dot_i16(t.row(row), centred, n);
        return t.scale[static_cast<std::size_t>(row)] *
               (static_cast<double>(dot) - s.c * static_cast<double>(t.sums[static_cast<std::size_t>(row)]));
    };
    double err = 1.0 - 2.0 * inv * project(q.mean, 0) + q.mean_sq;  // ||j' - x-bar||^2
    for (int k = 0; k < q.modes; ++k) {
        const double xi = inv * project(q.modes_q, k) - q.xt_mean[static_cast<std::size_t>(k)];
        err -= xi * xi;
    }
    for (int k = 0; k < q.params; ++k) dp[k] = inv * project(q.update, k) - q.u_mean[static_cast<std::size_t>(k)];
    return cx * (err > 0 ? err : 0.0);
}

double direct_error(const QuantizedView& q, double cx, const std::int16_t* samples) {
    const int n = q.pixels;
    std::vector<double> j(static_cast<std::size_t>(n));
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += samples[i];
    const double mean = sum / n;
    double sq = 0;
    for (int i = 0; i < n; ++i) sq += (samples[i] - mean) * (samples[i] - mean);
    if (!(sq > 1e-6)) return std::numeric_limits<double>::infinity();
    const double inv = 1.0 / std::sqrt(sq);
    std::vector<double> d(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) d[static_cast<std::size_t>(i)] = (samples[i] - mean) * inv - q.mean.row(0)[i] * q.mean.scale[0];
    std::vector<double> r = d;
    for (int k = 0; k < q.modes; ++k) {
        const std::int16_t* x = q.modes_q.row(k);
        const double sc = q.modes_q.scale[static_cast<std::size_t>(k)];
        double xi = 0;
        for (int i = 0; i < n; ++i) xi += x[i] * sc * d[static_cast<std::size_t>(i)];
        for (int i = 0; i < n; ++i) r[static_cast<std::size_t>(i)] -= xi * x[i] * sc;
    }
    double e = 0;
    for (double v : r) e += v * v;
    return cx * e;
}

}  // namespace facecap::tracker::internal
