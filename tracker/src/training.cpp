// View training: warp the fitted images, PCA, averaged central differences for G, U = -pinv(G).
#include "facecap/tracker/training.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/SVD>

#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {

double StepSizes::step(int j, const Eigen::VectorXd& p) const {
    if (j < 3) return rotation_deg;
    if (j == 3) return scale_rel * p[3];
    if (j < 6) return translation_rel * p[3];
    return au;
}

ViewSpec ViewSpec::for_yaw(double yaw) {
    ViewSpec s;
    s.yaw = yaw;
    if (std::abs(yaw) < 1e-9) {
        s.yaw_min = -25, s.yaw_max = 25;
    } else if (std::abs(std::abs(yaw) - 45) < 1e-9) {
        s.yaw_min = yaw > 0 ? 15 : -67.5;
        s.yaw_max = yaw > 0 ? 67.5 : -15;
    } else if (std::abs(std::abs(yaw) - 90) < 1e-9) {
        s.yaw_min = yaw > 0 ? 60 : -125;
        s.yaw_max = yaw > 0 ? 125 : -60;
    } else {
        throw std::invalid_argument("views are 0, +-45 and +-90 degrees, not " + std::to_string(yaw));
    }
    return s;
}

Eigen::VectorXf sample_texture(const cv::Mat& frame, const Eigen::Matrix2Xd& vertices, const BaryLut& lut) {
    Eigen::VectorXf j(lut.pixel_count());
    const WarpResult r = warp_float_bilinear(frame, vertices, lut, j.data());
    if (!r.ok()) throw std::runtime_error(std::string("warp failed: ") + to_string(r.status));
    normalize_texture(j);
    return j;
}

ViewModel train_view(const CandideModel& model, const std::vector<TrainingSample>& samples, const ViewSpec& spec,
                     const NormalizedFaceOptions& face_options, const TrainOptions& opt) {
    ViewModel v;
    v.spec = spec;
    v.face_options = face_options;
    v.face = spec.yaw == 0 ? NormalizedFace::frontal(model, face_options) : NormalizedFace::view(model, spec.yaw, face_options);
    v.lut = BaryLut::build(v.face);
    v.cx = 1.0 / v.lut.pixel_count();

    std::vector<const TrainingSample*> used;
    for (const auto& s : samples)
        if (s.params.pose.ry >= spec.yaw_min && s.params.pose.ry <= spec.yaw_max) used.push_back(&s);
    if (used.size() < 2)
        throw std::runtime_error("view " + std::to_string(static_cast<int>(spec.yaw)) + ": only " +
                                 std::to_string(used.size()) + " training image(s) with yaw in [" +
                                 std::to_string(spec.yaw_min) + ", " + std::to_string(spec.yaw_max) + "]");
    v.images = static_cast<int>(used.size());

    std::vector<ShapedModel> shaped;
    std::vector<Eigen::VectorXf> textures;
    for (const TrainingSample* s : used) {
        shaped.emplace_back(model, s->base, opt.aus);
        textures.push_back(sample_texture(s->frame, shaped.back().project(s->params), v.lut));
    }
    if (opt.progress) opt.progress("view " + std::to_string(static_cast<int>(spec.yaw)) + ": " + std::to_string(used.size()) +
                                   " images warped");
    v.texture = build_texture_model(textures, opt.modes, opt.variance);
    double res = 0;
    for (const auto& t : textures) res += static_cast<double>(v.texture.residual(t).squaredNorm());
    v.train_residual = res / static_cast<double>(textures.size());

    // G_j = mean over images and k of (j(p + k h q_j) - j(p - k h q_j)) / (2 k h), projected off the texture
    // space: r = (I - X X^T)(j - x-bar) is linear in j, so the projection is done once at the end.
    const int d = FaceParams::kPoseDims + opt.aus.size();
    const int n_pix = v.lut.pixel_count();
    Eigen::MatrixXd diff = Eigen::MatrixXd::Zero(n_pix, d);
    const int K = opt.steps.steps;
    for (std::size_t n = 0; n < used.size(); ++n) {
        const Eigen::VectorXd p0 = used[n]->params.to_vector();
        for (int j = 0; j < d; ++j) {
            const double h = opt.steps.step(j, p0);
            for (int k = 1; k <= K; ++k) {
                Eigen::VectorXd pp = p0, pm = p0;
                pp[j] += k * h;
                pm[j] -= k * h;
                const Eigen::VectorXf jp = sample_texture(used[n]->frame, shaped[n].project(FaceParams::from_vector(pp)), v.lut);
                const Eigen::VectorXf jm = sample_texture(used[n]->frame, shaped[n].project(FaceParams::from_vector(pm)), v.lut);
                diff.col(j) += (jp - jm).cast<double>() / (2.0 * k * h);
            }
        }
        if (opt.progress)
            opt.progress("view " + std::to_string(static_cast<int>(spec.yaw)) + ": perturbations of image " +
                         std::to_string(n + 1) + "/" + std::to_string(used.size()) + " done (" +
                         std::to_string(2 * K * d) + " warps)");
    }
    diff /= static_cast<double>(used.size() * static_cast<std::size_t>(K));
    const Eigen::MatrixXd x = v.texture.modes.cast<double>();
    const Eigen::MatrixXd g = diff - x * (x.transpose() * diff);
    v.gradient = g.cast<float>();

    Eigen::JacobiSVD<Eigen::MatrixXd> svd(g, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::VectorXd sv = svd.singularValues();
    v.condition = sv[sv.size() - 1] > 0 ? sv[0] / sv[sv.size() - 1] : INFINITY;
    Eigen::VectorXd inv = sv;
    for (Eigen::Index i = 0; i < inv.size(); ++i) inv[i] = sv[i] > 1e-12 * sv[0] ? 1.0 / sv[i] : 0.0;
    const Eigen::MatrixXd pinv = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
    v.update = (-pinv).cast<float>();
    return v;
}

double residual_energy(const ViewModel& view, const cv::Mat& frame, const ShapedModel& shaped, const FaceParams& p) {
    return static_cast<double>(view.texture.residual(sample_texture(frame, shaped.project(p), view.lut)).squaredNorm());
}

}  // namespace facecap::tracker
