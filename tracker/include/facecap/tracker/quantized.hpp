// Quantised tables of a view for the fixed-point tracker: int16 with a scale per row (U is not bounded by 1).
#pragma once

#include <cstdint>
#include <vector>

namespace facecap::tracker {

struct ViewModel;

// value ~= q * scale, with q in [-32767, 32767] and scale = max |value| / 32767 per row.
struct QuantizedRows {
    int rows = 0, cols = 0;
    std::vector<std::int16_t> q;     // rows x cols, row-major
    std::vector<double> scale;       // per row
    std::vector<std::int64_t> sums;  // per row: sum of q (for the exact DC correction)
    const std::int16_t* row(int r) const { return q.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(cols); }
};

struct QuantizedView {
    int pixels = 0, modes = 0, params = 0;
    QuantizedRows mean;    // 1 x pixels: x-bar
    QuantizedRows modes_q;  // modes x pixels: X^T
    QuantizedRows update;  // params x pixels: U' = U (I - X X^T), so an update needs no residual image
    // Constants of the fast formulas, from the dequantised tables (double):
    std::vector<double> xt_mean;  // X^T x-bar
    std::vector<double> u_mean;   // U' x-bar
    double mean_sq = 0;           // ||x-bar||^2
};

QuantizedView quantize_view(const ViewModel& view);
QuantizedRows quantize_rows(const float* data, int rows, int cols, bool row_major);

}  // namespace facecap::tracker
