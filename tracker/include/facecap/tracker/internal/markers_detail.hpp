// Shared pieces of the virtual-marker criteria (markers_criteria.cpp) and tracker (markers.cpp).
#pragma once

#include <vector>

namespace facecap::tracker::detail {

// Equal-population bins from integer ranks: rank[i] in [0, rank_count) (equal values share a rank), n pixels.
// Pixel i goes to bin floor(bins * (below + count / 2) / n), where below/count are the pixels ranked lower /
// equal: the mid-rank, so ties share a bin and any strictly increasing remap leaves the bins unchanged.
// `scratch` is resized to rank_count.
void bins_from_ranks(const int* rank, int n, int rank_count, int bins, int* out_bin,
                     std::vector<int>& scratch);

// Dense ranks (0, 1, ... over the distinct values) of n floats; returns the number of distinct values.
int dense_ranks(const float* v, int n, int* out_rank);

// Mutual information (nats) and the two marginal entropies of two bin label arrays.
struct MiResult {
    double mi = 0, h_a = 0, h_b = 0;
};
MiResult mutual_information_bins(const int* a, const int* b, int n, int bins,
                                 std::vector<int>& joint_scratch);

// Parabola vertex offset in [-0.5, 0.5] through (-1, left), (0, centre), (1, right) for a maximum at centre.
double parabolic_peak(double left, double centre, double right);

}  // namespace facecap::tracker::detail
