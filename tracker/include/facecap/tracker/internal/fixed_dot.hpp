// Integer kernels of the fixed-point tracker: packed quantised tables, int16 dot products with exact integer
// accumulation (portable scalar, SSE2 and AVX2 on x86-64, NEON on aarch64: all give identical results), and
// the fast error and update formulas. The tracker's warps: span_warp.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "facecap/tracker/internal/kernels.hpp"
#include "facecap/tracker/quantized.hpp"
#include "facecap/tracker/tracker.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker::internal {

// ---- The unpacked reference path (kept as the oracle of the packed one) ----

// sum_i a[i] * b[i], exact (int64). Scalar and (aarch64) NEON versions give the same result.
std::int64_t dot_i16(const std::int16_t* a, const std::int16_t* b, int n);
std::int64_t dot_i16_scalar(const std::int16_t* a, const std::int16_t* b, int n);

// From warped samples j (grey x 16): the DC-removed samples d = j - round(mean) into `centred`, then
//   e  = c_x ( ||j' - x-bar||^2 - ||X^T (j' - x-bar)||^2 )      with j' = (j - mean) / ||j - mean||
//   dp = U' (j' - x-bar) = U (I - X X^T)(j' - x-bar) = U r
// using only dot products of d with the quantised tables; the exact DC correction uses each row's sum.
// Returns +inf (and dp = 0) for a flat texture.
double fast_error_and_update(const QuantizedView& q, double cx, const std::int16_t* samples,
                             std::int16_t* centred, double* dp);

// The same error computed the slow way: the residual image r = j' - x-bar - X X^T (j' - x-bar) formed
// explicitly from the dequantised tables (double), then summed. The oracle of the fast formula.
double direct_error(const QuantizedView& q, double cx, const std::int16_t* samples);

// ---- The packed path used by the tracker ----

// Samples are grey x 16, so 0 <= j <= kMaxSample; the SIMD kernels rely on it to accumulate exactly in int32.
inline constexpr int kMaxSample = 255 * 16;
inline constexpr int kBlockPixels = 8;  // one 128-bit vector of int16
inline constexpr int kGroupRows = 4;    // table rows dotted in one pass over the samples

// 64-byte aligned int16 storage, zero-filled (a padded sample buffer or a packed table).
class AlignedI16 {
  public:
    AlignedI16() = default;
    explicit AlignedI16(std::size_t n);
    std::int16_t* data() { return p_.get(); }
    const std::int16_t* data() const { return p_.get(); }
    std::size_t size() const { return n_; }

  private:
    struct Free {
        void operator()(std::int16_t* p) const;
    };
    std::unique_ptr<std::int16_t[], Free> p_;
    std::size_t n_ = 0;
};

// One view's tables laid out for one streaming pass per group of kGroupRows rows: element (row r, pixel i)
// of group g = r / kGroupRows sits at ((g * blocks + i / 8) * kGroupRows + r % kGroupRows) * 8 + i % 8, rows
// and pixels padded with zeros. Rows: [0, error_rows) are x-bar then the m modes (all the error needs),
// [error_rows, error_rows + update_rows) the d rows of U'. error_rows and update_rows are multiples of
// kGroupRows.
struct PackedView {
    int pixels = 0, blocks = 0, modes = 0, params = 0;
    int error_rows = 0, update_rows = 0;
    AlignedI16 q;
    std::vector<double> scale;       // per packed row (0 for padding)
    std::vector<std::int64_t> sums;  // per packed row: sum of its quantised values
    std::vector<double> xt_mean, u_mean;
    double mean_sq = 0;
    int padded_pixels() const { return blocks * kBlockPixels; }
    std::size_t bytes() const;  // heap memory held
};
// order (optional): packed pixel k is the view's mask pixel order[k] (a permutation: the samples of a warp
// in ViewWarp::order()). The error and update are sums over the pixels, exact in integers, so they do not
// depend on the order.
PackedView pack_view(const QuantizedView& q, std::span<const int> order = {});

// dots[r] = sum_i table row r . samples for the rows [first_row, first_row + rows) (multiples of
// kGroupRows); samples has padded_pixels() entries in [0, kMaxSample], zeros past pixels.
void packed_dots(const PackedView& v, int first_row, int rows, const std::int16_t* samples,
                 std::int64_t* dots, Isa isa);
// sum_i j_i and sum_i j_i^2 over the padded samples.
void sample_sums(const std::int16_t* samples, int blocks, std::int64_t& sum, std::int64_t& sum_sq,
                 Isa isa);

// What the update needs from the error evaluation of the same samples.
struct FixedEvalState {
    std::int64_t sum = 0;  // sum of the samples
    double g = 0;          // 1 / sqrt(n * (n sum j^2 - (sum j)^2)) = 1 / (n ||j - mean||)
    bool flat = true;
};

// e = c_x (||j' - x-bar||^2 - ||X^T (j' - x-bar)||^2), the quantities above in exact integers: with S = sum j
// and a row w = scale * q, n w . (j - mean) = scale (n q . j - S sum(q)) exactly, and
// w . j' = scale (n q . j - S sum(q)) * g. +inf for a flat texture. Fills `state` for packed_update.
double packed_error(const PackedView& v, double cx, const std::int16_t* samples, FixedEvalState& state,
                    Isa isa);
// dp = U' (j' - x-bar) for the samples packed_error just saw (dp = 0 for a flat texture).
void packed_update(const PackedView& v, const std::int16_t* samples, const FixedEvalState& state, double* dp,
                   Isa isa);

// The fixed-point tracker with one ISA's kernels (make_tracker(bundle, TrackerKind::Fixed) uses best_isa()).
// Throws std::invalid_argument for an ISA this CPU lacks or a bundle without quantised tables.
std::unique_ptr<Tracker> make_fixed_tracker(const ModelBundle& bundle, TrackerConfig config, Isa isa);

}  // namespace facecap::tracker::internal
