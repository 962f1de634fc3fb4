// Texture PCA through the small Gram matrix (samples << pixels), in double for stability.
#include "facecap/tracker/texture_model.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace facecap::tracker {

bool normalize_texture(Eigen::Ref<Eigen::VectorXf> j) {
    if (j.size() == 0) return false;
    double sum = 0;
    for (Eigen::Index i = 0; i < j.size(); ++i) sum += j[i];
    const float mean = static_cast<float>(sum / static_cast<double>(j.size()));
    j.array() -= mean;
    double sq = 0;
    for (Eigen::Index i = 0; i < j.size(); ++i) sq += static_cast<double>(j[i]) * j[i];
    if (!(sq > 1e-12)) {
        j.setZero();
        return false;
    }
    j /= static_cast<float>(std::sqrt(sq));
    return true;
}

Eigen::VectorXf TextureModel::residual(const Eigen::VectorXf& j) const {
    const Eigen::VectorXf d = j - mean;
    return d - modes * (modes.transpose() * d);
}

TextureModel build_texture_model(const std::vector<Eigen::VectorXf>& samples, int modes, double variance) {
    if (samples.size() < 2) throw std::invalid_argument("texture model: need at least 2 training samples");
    const Eigen::Index n = samples.front().size();
    const Eigen::Index k = static_cast<Eigen::Index>(samples.size());
    Eigen::MatrixXd a(n, k);
    for (Eigen::Index c = 0; c < k; ++c) {
        if (samples[static_cast<std::size_t>(c)].size() != n) throw std::invalid_argument("texture model: sample sizes differ");
        a.col(c) = samples[static_cast<std::size_t>(c)].cast<double>();
    }
    TextureModel tm;
    const Eigen::VectorXd mean = a.rowwise().mean();
    a.colwise() -= mean;
    // Eigen-decomposition of the k x k Gram matrix; eigenvectors map back to pixel space through A.
    const Eigen::MatrixXd gram = a.transpose() * a / static_cast<double>(k);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gram);
    const Eigen::VectorXd ev = es.eigenvalues().reverse();
    const Eigen::MatrixXd vec = es.eigenvectors().rowwise().reverse();
    double total = 0;
    for (Eigen::Index i = 0; i < ev.size(); ++i) total += std::max(ev[i], 0.0);
    int keep = 0;
    const int max_modes = static_cast<int>(k) - 1;
    if (modes > 0) {
        keep = std::min(modes, max_modes);
    } else {
        double acc = 0;
        while (keep < max_modes && acc < variance * total) acc += std::max(ev[keep++], 0.0);
    }
    tm.mean = mean.cast<float>();
    tm.modes.resize(n, keep);
    tm.variances.resize(keep);
    double kept = 0;
    for (int m = 0; m < keep; ++m) {
        Eigen::VectorXd u = a * vec.col(m);
        const double norm = u.norm();
        if (!(norm > 1e-12)) throw std::runtime_error("texture model: degenerate training set (identical samples?)");
        u /= norm;
        Eigen::Index imax = 0;
        u.cwiseAbs().maxCoeff(&imax);
        if (u[imax] < 0) u = -u;
        tm.modes.col(m) = u.cast<float>();
        tm.variances[m] = static_cast<float>(ev[m]);
        kept += ev[m];
    }
    tm.total_variance = total;
    tm.variance_explained = total > 0 ? kept / total : 0;
    return tm;
}

}  // namespace facecap::tracker
