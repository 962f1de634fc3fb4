// Shape-free texture model (thesis 3.6, 3.11): DC-removed unit-norm texture vectors, PCA eigenfaces, residual.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace facecap::tracker {

// DC level removal and unit norm, in place; returns false (and leaves zeros) for a flat texture.
bool normalize_texture(Eigen::Ref<Eigen::VectorXf> j);

struct TextureModel {
    Eigen::VectorXf mean;       // x-bar, N
    Eigen::MatrixXf modes;      // X, N x m, orthonormal columns (eigenfaces)
    Eigen::VectorXf variances;  // eigenvalue of each kept mode
    double variance_explained = 0;  // fraction of the training variance the kept modes hold
    double total_variance = 0;

    int pixels() const { return static_cast<int>(mean.size()); }
    int mode_count() const { return static_cast<int>(modes.cols()); }
    // r = j - x-bar - X X^T (j - x-bar) for a normalised texture j.
    Eigen::VectorXf residual(const Eigen::VectorXf& j) const;
};

// PCA of normalised samples. `modes` > 0 keeps that many modes (at most samples - 1); otherwise the fewest
// modes explaining `variance` of the total. Deterministic (sign of each mode fixed: largest |entry| positive).
TextureModel build_texture_model(const std::vector<Eigen::VectorXf>& samples, int modes, double variance);

}  // namespace facecap::tracker
