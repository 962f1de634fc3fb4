// Quantisation of a view's tables; only basic IEEE operations, so the result is the same on every CPU.
#include "facecap/tracker/quantized.hpp"

#include <cmath>

#include "facecap/tracker/training.hpp"

namespace facecap::tracker {

QuantizedRows quantize_rows(const float* data, int rows, int cols, bool row_major) {
    QuantizedRows out;
    out.rows = rows;
    out.cols = cols;
    out.q.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
    out.scale.resize(static_cast<std::size_t>(rows));
    out.sums.resize(static_cast<std::size_t>(rows));
    auto at = [&](int r, int c) {
        return static_cast<double>(row_major ? data[static_cast<std::size_t>(r) * cols + c] : data[static_cast<std::size_t>(c) * rows + r]);
    };
    for (int r = 0; r < rows; ++r) {
        double mx = 0;
        for (int c = 0; c < cols; ++c) mx = std::max(mx, std::abs(at(r, c)));
        const double scale = mx > 0 ? mx / 32767.0 : 1.0;
        std::int64_t sum = 0;
        for (int c = 0; c < cols; ++c) {
            // Round half away from zero by hand (no libm rounding mode dependence).
            const double v = at(r, c) / scale;
            const long q = static_cast<long>(v < 0 ? v - 0.5 : v + 0.5);
            const std::int16_t qc = static_cast<std::int16_t>(std::max(-32767L, std::min(32767L, q)));
            out.q[static_cast<std::size_t>(r) * cols + c] = qc;
            sum += qc;
        }
        out.scale[static_cast<std::size_t>(r)] = scale;
        out.sums[static_cast<std::size_t>(r)] = sum;
    }
    return out;
}

QuantizedView quantize_view(const ViewModel& view) {
    QuantizedView qv;
    const auto& tm = view.texture;
    qv.pixels = tm.pixels();
    qv.modes = tm.mode_count();
    qv.params = static_cast<int>(view.update.rows());
    qv.mean = quantize_rows(tm.mean.data(), 1, qv.pixels, true);
    // Eigen matrices are column-major: modes (pixels x m) is laid out as X^T row-major.
    qv.modes_q = quantize_rows(tm.modes.data(), qv.modes, qv.pixels, true);
    const Eigen::MatrixXd x = tm.modes.cast<double>();
    const Eigen::MatrixXd u = view.update.cast<double>();
    const Eigen::MatrixXd u_prime = u - (u * x) * x.transpose();
    const Eigen::MatrixXf u_prime_f = u_prime.cast<float>();
    // U' (params x pixels, column-major): element (k, i) at i * params + k.
    qv.update = quantize_rows(u_prime_f.data(), qv.params, qv.pixels, false);

    // Constants from the dequantised tables, so the fast formulas match the tables actually used.
    auto deq = [](const QuantizedRows& t, int r) {
        Eigen::VectorXd v(t.cols);
        for (int c = 0; c < t.cols; ++c) v[c] = t.row(r)[c] * t.scale[static_cast<std::size_t>(r)];
        return v;
    };
    const Eigen::VectorXd mean = deq(qv.mean, 0);
    qv.mean_sq = mean.squaredNorm();
    for (int k = 0; k < qv.modes; ++k) qv.xt_mean.push_back(deq(qv.modes_q, k).dot(mean));
    for (int k = 0; k < qv.params; ++k) qv.u_mean.push_back(deq(qv.update, k).dot(mean));
    return qv;
}

}  // namespace facecap::tracker
