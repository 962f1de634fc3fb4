// Integer kernels of the fixed-point tracker: DC statistics and int16 dot products with int64 accumulation.
#pragma once

#include <cstdint>

#include "facecap/tracker/quantized.hpp"

namespace facecap::tracker::internal {

// sum_i a[i] * b[i], exact (int64). Scalar and (aarch64) NEON versions give the same result.
std::int64_t dot_i16(const std::int16_t* a, const std::int16_t* b, int n);
std::int64_t dot_i16_scalar(const std::int16_t* a, const std::int16_t* b, int n);

// From warped samples j (grey x 16): the DC-removed samples d = j - round(mean) into `centred`, then
//   e  = c_x ( ||j' - x-bar||^2 - ||X^T (j' - x-bar)||^2 )      with j' = (j - mean) / ||j - mean||
//   dp = U' (j' - x-bar) = U (I - X X^T)(j' - x-bar) = U r
// using only dot products of d with the quantised tables; the exact DC correction uses each row's sum.
// Returns +inf (and dp = 0) for a flat texture.
double fast_error_and_update(const QuantizedView& q, double cx, const std::int16_t* samples, std::int16_t* centred,
                             double* dp);

// The same error computed the slow way: the residual image r = j' - x-bar - X X^T (j' - x-bar) formed
// explicitly from the dequantised tables (double), then summed. The oracle of the fast formula.
double direct_error(const QuantizedView& q, double cx, const std::int16_t* samples);

}  // namespace facecap::tracker::internal
