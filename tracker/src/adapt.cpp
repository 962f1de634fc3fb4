// Landmark fitting: head-pose start (4.2.3), then the landmark energy (4.2.4) minimised per image by
// Levenberg-Marquardt, alternating with a linear ridge solve for the person's shared static shape.
#include "facecap/tracker/adapt.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

#include "facecap/tracker/error_measure.hpp"

namespace facecap::tracker {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

int jaw_count(Markup m) {
    switch (m) {
        case Markup::Fgnet68: return 15;
        case Markup::Ibug68: return 17;
        case Markup::Imm58: return 13;
    }
    return 0;
}

Eigen::Vector3d mean_of(const Eigen::Matrix3Xd& g, const std::vector<int>& v) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int i : v) s += g.col(i);
    return s / static_cast<double>(v.size());
}

// Per image, the fixed data of one correspondence in the current person shape.
struct Target {
    Eigen::Vector2d y;             // landmark position, pixels
    double base_weight;            // from the correspondence table
    double weight;                 // current IRLS weight
    Eigen::Vector3d base;          // person base point (model units)
    std::vector<Eigen::Vector3d> au;  // displacement per selected AU at this point
};

struct ImageProblem {
    std::vector<Target> targets;
    double iod_px = 1;
};

Eigen::Matrix<double, 2, 3> projection_rows(const Pose& p) {
    return (mirror_matrix() * rotation_matrix(p.rx, p.ry, p.rz)).topRows<2>();
}

Eigen::Vector2d predict(const Target& t, const Pose& pose, const Eigen::Matrix<double, 2, 3>& r2,
                        const std::vector<double>& alpha) {
    Eigen::Vector3d v = t.base;
    for (std::size_t k = 0; k < alpha.size(); ++k) v += alpha[k] * t.au[k];
    return pose.scale * (r2 * v) + Eigen::Vector2d(pose.tx, pose.ty);
}

// Weighted residuals of one image: 2 per target, plus the AU prior rows.
Eigen::VectorXd residuals(const ImageProblem& prob, const Eigen::VectorXd& theta, double au_prior) {
    const FaceParams fp = FaceParams::from_vector(theta);
    const auto r2 = projection_rows(fp.pose);
    const int n = static_cast<int>(prob.targets.size());
    Eigen::VectorXd r(2 * n + static_cast<int>(fp.alpha.size()));
    for (int i = 0; i < n; ++i) {
        const Target& t = prob.targets[static_cast<std::size_t>(i)];
        r.segment<2>(2 * i) = std::sqrt(t.weight) * (predict(t, fp.pose, r2, fp.alpha) - t.y);
    }
    for (std::size_t k = 0; k < fp.alpha.size(); ++k)
        r[2 * n + static_cast<int>(k)] = std::sqrt(au_prior) * prob.iod_px * fp.alpha[k];
    return r;
}

void clamp_units(Eigen::VectorXd& theta, double bound) {
    for (int i = FaceParams::kPoseDims; i < theta.size(); ++i) theta[i] = std::clamp(theta[i], -bound, bound);
    theta[3] = std::max(theta[3], 1e-3);
}

// Levenberg-Marquardt with a central-difference Jacobian; parameters projected onto their bounds.
Eigen::VectorXd levenberg_marquardt(const ImageProblem& prob, Eigen::VectorXd theta, const AdaptOptions& opt,
                                    int max_iter = 60) {
    const int d = static_cast<int>(theta.size());
    Eigen::VectorXd r = residuals(prob, theta, opt.au_prior);
    double cost = r.squaredNorm();
    double lambda = 1e-3;
    for (int it = 0; it < max_iter; ++it) {
        Eigen::MatrixXd jac(r.size(), d);
        for (int j = 0; j < d; ++j) {
            double h = j < 3 ? 1e-4 : (j == 3 ? 1e-5 * theta[3] : (j < 6 ? 1e-3 : 1e-6));
            Eigen::VectorXd tp = theta, tm = theta;
            tp[j] += h;
            tm[j] -= h;
            jac.col(j) = (residuals(prob, tp, opt.au_prior) - residuals(prob, tm, opt.au_prior)) / (2 * h);
        }
        const Eigen::MatrixXd jtj = jac.transpose() * jac;
        const Eigen::VectorXd jtr = jac.transpose() * r;
        bool improved = false;
        for (int tries = 0; tries < 10; ++tries) {
            Eigen::MatrixXd a = jtj;
            a.diagonal() += lambda * (jtj.diagonal().array() + 1e-9).matrix();
            Eigen::VectorXd step = a.ldlt().solve(-jtr);
            Eigen::VectorXd cand = theta + step;
            clamp_units(cand, opt.unit_bound);
            Eigen::VectorXd rc = residuals(prob, cand, opt.au_prior);
            const double c = rc.squaredNorm();
            if (c < cost) {
                const double gain = cost - c;
                theta = cand;
                r = rc;
                cost = c;
                lambda = std::max(lambda * 0.3, 1e-9);
                improved = true;
                if (gain < 1e-12 * (1 + cost)) return theta;
                break;
            }
            lambda *= 10;
        }
        if (!improved) break;
    }
    return theta;
}

double interocular(const Landmarks& lm) {
    const auto& table = semantic_points();
    return (lm.points.at(static_cast<std::size_t>(markup_index(table[0], lm.markup))) -
            lm.points.at(static_cast<std::size_t>(markup_index(table[3], lm.markup))))
        .norm();
}

ImageProblem make_problem(const std::vector<Correspondence>& corr, const Landmarks& lm, const Eigen::Matrix3Xd& base,
                          const std::vector<Eigen::Matrix3Xd>& au_fields, const std::vector<int>& skip) {
    ImageProblem p;
    p.iod_px = interocular(lm);
    for (const auto& c : corr) {
        if (std::find(skip.begin(), skip.end(), c.landmark) != skip.end()) continue;
        Target t;
        t.y = lm.points.at(static_cast<std::size_t>(c.landmark));
        t.base_weight = t.weight = c.weight;
        t.base = mean_of(base, c.vertices);
        for (const auto& f : au_fields) t.au.push_back(mean_of(f, c.vertices));
        p.targets.push_back(std::move(t));
    }
    return p;
}

Eigen::Matrix3Xd dense(const DeformationUnit& u, int n) {
    Eigen::Matrix3Xd d = Eigen::Matrix3Xd::Zero(3, n);
    for (const auto& disp : u.displacements) d.col(disp.vertex) = disp.delta;
    return d;
}

// Robust reweighting towards the sum of distances: w = base / max(d, delta).
void reweight(ImageProblem& prob, const Eigen::VectorXd& theta) {
    const FaceParams fp = FaceParams::from_vector(theta);
    const auto r2 = projection_rows(fp.pose);
    const double delta = 0.003 * prob.iod_px;
    for (auto& t : prob.targets) {
        const double dist = (predict(t, fp.pose, r2, fp.alpha) - t.y).norm();
        t.weight = t.base_weight * prob.iod_px * 0.02 / std::max(dist, delta);
    }
}

}  // namespace

std::vector<Correspondence> correspondences(Markup markup) {
    std::vector<Correspondence> out;
    for (const auto& p : semantic_points()) {
        const int idx = markup_index(p, markup);
        if (idx < 0 || p.candide3.empty()) continue;
        out.push_back({p.name, idx, p.candide3, p.scored ? 1.0 : 0.5, p.scored});
    }
    // Eyelid mid-points: CANDIDE-3 has an outer and an inner lid vertex on each lid; their mean is the middle.
    if (markup == Markup::Fgnet68) {
        out.push_back({"right_eye_top", 28, {52, 54}, 0.5, false});
        out.push_back({"right_eye_bottom", 30, {55, 57}, 0.5, false});
        out.push_back({"left_eye_top", 33, {19, 21}, 0.5, false});
        out.push_back({"left_eye_bottom", 35, {22, 24}, 0.5, false});
    } else if (markup == Markup::Ibug68) {
        out.push_back({"right_eye_top", 38, {52, 54}, 0.5, false});
        out.push_back({"right_eye_bottom", 40, {55, 57}, 0.5, false});
        out.push_back({"left_eye_top", 43, {19, 21}, 0.5, false});
        out.push_back({"left_eye_bottom", 47, {22, 24}, 0.5, false});
    }
    return out;
}

const std::vector<std::string>& asymmetric_term_names() {
    static const std::vector<std::string> names = {"chin_sideways", "mouth_tilt", "brow_tilt"};
    return names;
}

std::vector<Eigen::Matrix3Xd> asymmetric_terms(const CandideModel& model) {
    const int n = model.vertex_count();
    std::vector<Eigen::Matrix3Xd> terms;
    // Chin sideways: the file's own jaw-shift unit, as a static offset.
    const int shift = model.animation_unit_index("FAP15_shift_jaw");
    terms.push_back(shift >= 0 ? dense(model.animation_units[static_cast<std::size_t>(shift)], n)
                               : Eigen::Matrix3Xd::Zero(3, n));
    // Tilts: vertical displacement proportional to x (a small in-plane rotation of the feature).
    auto tilt = [&](std::initializer_list<int> vs) {
        Eigen::Matrix3Xd d = Eigen::Matrix3Xd::Zero(3, n);
        for (int v : vs)
            if (v < n) d(1, v) = model.vertices[static_cast<std::size_t>(v)].x();
        return d;
    };
    terms.push_back(tilt({7, 8, 31, 33, 40, 64, 66, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89}));
    terms.push_back(tilt({15, 16, 17, 18, 48, 49, 50, 51}));
    return terms;
}

Eigen::Matrix3Xd person_base(const CandideModel& model, const PersonShape& shape) {
    Eigen::Matrix3Xd g = deform_full(model, shape.sigma, {});
    if (!shape.asym.empty()) {
        const auto terms = asymmetric_terms(model);
        for (std::size_t i = 0; i < shape.asym.size() && i < terms.size(); ++i) g += shape.asym[i] * terms[i];
    }
    return g;
}

Pose estimate_head_pose(const CandideModel& model, const Landmarks& lm) {
    const auto& table = semantic_points();
    auto pt = [&](const char* name) -> Eigen::Vector2d {
        for (const auto& p : table)
            if (std::string(p.name) == name) return lm.points.at(static_cast<std::size_t>(markup_index(p, lm.markup)));
        throw std::logic_error("no semantic point");
    };
    const Eigen::Vector2d ro = pt("right_eye_outer"), ri = pt("right_eye_inner");
    const Eigen::Vector2d li = pt("left_eye_inner"), lo = pt("left_eye_outer");
    const Eigen::Vector2d mr = pt("right_mouth_corner"), ml = pt("left_mouth_corner");
    // Roll: mean angle of the right eye, the left eye and the line between the eye centres (image left to right).
    auto angle = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return std::atan2(b.y() - a.y(), b.x() - a.x()); };
    const double theta = (angle(ro, ri) + angle(li, lo) + angle(0.5 * (ro + ri), 0.5 * (li + lo))) / 3.0;
    const Eigen::Vector2d eye_mid = 0.25 * (ro + ri + li + lo);
    const Eigen::Rotation2Dd unroll(-theta);
    auto level = [&](const Eigen::Vector2d& p) -> Eigen::Vector2d { return unroll * (p - eye_mid); };

    // Yaw from the face-edge asymmetry (jaw contour) at the eye, nose and mouth heights.
    double yaw_sum = 0;
    int yaw_n = 0;
    const int jc = jaw_count(lm.markup);
    std::vector<Eigen::Vector2d> jaw;
    for (int i = 0; i < jc; ++i) jaw.push_back(level(lm.points.at(static_cast<std::size_t>(i))));
    const Eigen::Vector2d feats[3] = {Eigen::Vector2d::Zero(), level(pt("nose_bottom_centre")), level(0.5 * (mr + ml))};
    for (const auto& f : feats) {
        double left = 1e300, right = -1e300;
        for (std::size_t i = 0; i + 1 < jaw.size(); ++i) {
            const Eigen::Vector2d a = jaw[i], b = jaw[i + 1];
            if ((a.y() - f.y()) * (b.y() - f.y()) > 0 || a.y() == b.y()) continue;
            const double x = a.x() + (f.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
            left = std::min(left, x);
            right = std::max(right, x);
        }
        if (!(right > left)) continue;
        const double half = 0.5 * (right - left);
        const double to_left = f.x() - left, to_right = right - f.x();
        const double delta = half - std::min(to_left, to_right);
        // Features closer to the image's right edge: the subject turned to their own left (+yaw).
        const double beta = std::asin(std::clamp(delta / half, 0.0, 1.0)) * kDeg * (to_right < to_left ? 1 : -1);
        yaw_sum += beta;
        ++yaw_n;
    }
    Pose pose;
    pose.rz = -theta * kDeg;  // +rz is counter-clockwise on screen, image y points down
    pose.ry = yaw_n ? yaw_sum / yaw_n : 0.0;
    // Scale from the eye-to-mouth height (insensitive to yaw) and the eye distance (corrected for yaw).
    const Eigen::Matrix3Xd g = deform_full(model, {}, {});
    const double model_eye_y = 0.25 * (g(1, 20) + g(1, 23) + g(1, 53) + g(1, 56));
    const double model_mouth_y = 0.5 * (g(1, 31) + g(1, 64));
    const double model_iod = g(0, 20) - g(0, 53);
    const double px_height = level(0.5 * (mr + ml)).y();
    const double px_iod = (lo - ro).norm();
    const double s1 = px_height / (model_eye_y - model_mouth_y);
    const double s2 = px_iod / (model_iod * std::max(std::cos(pose.ry / kDeg), 0.5));
    pose.scale = 0.5 * (s1 + s2);
    // Translation: put the model's eye centre on the observed one.
    const Eigen::Matrix<double, 2, 3> r2 = projection_rows(pose);
    const Eigen::Vector3d model_eye = 0.25 * (g.col(20) + g.col(23) + g.col(53) + g.col(56));
    const Eigen::Vector2d proj = pose.scale * (r2 * model_eye);
    pose.tx = eye_mid.x() - proj.x();
    pose.ty = eye_mid.y() - proj.y();
    return pose;
}

namespace {

struct PersonState {
    std::vector<ImageProblem> problems;
    std::vector<Eigen::VectorXd> theta;
};

std::vector<Eigen::Matrix3Xd> selected_fields(const CandideModel& model, const AuSelection& aus) {
    std::vector<Eigen::Matrix3Xd> f;
    for (int i : aus.indices()) f.push_back(dense(model.animation_units.at(static_cast<std::size_t>(i)), model.vertex_count()));
    return f;
}

// Linear ridge solve for [sigma; asym] with every image's pose and AUs fixed.
PersonShape solve_shape(const CandideModel& model, const std::vector<Correspondence>& corr,
                        const std::vector<Landmarks>& images, const std::vector<ImageProblem>& problems,
                        const std::vector<Eigen::VectorXd>& theta, const std::vector<Eigen::Matrix3Xd>& au_fields,
                        const AdaptOptions& opt) {
    const int n = model.vertex_count();
    std::vector<Eigen::Matrix3Xd> cols;
    for (const auto& su : model.shape_units) cols.push_back(dense(su, n));
    const std::size_t n_sigma = cols.size();
    if (opt.asymmetric)
        for (auto& t : asymmetric_terms(model)) cols.push_back(std::move(t));
    const int m = static_cast<int>(cols.size());
    const Eigen::Matrix3Xd mean = deform_full(model, {}, {});
    Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd atb = Eigen::VectorXd::Zero(m);
    double iod_sum = 0;
    for (std::size_t img = 0; img < images.size(); ++img) {
        const FaceParams fp = FaceParams::from_vector(theta[img]);
        const auto r2 = projection_rows(fp.pose);
        const ImageProblem& prob = problems[img];
        iod_sum += prob.iod_px;
        std::size_t ti = 0;
        for (const auto& c : corr) {
            if (std::find(opt.skip_landmarks.begin(), opt.skip_landmarks.end(), c.landmark) != opt.skip_landmarks.end())
                continue;
            const Target& t = prob.targets[ti++];
            Eigen::Vector3d v = mean_of(mean, c.vertices);
            for (std::size_t k = 0; k < fp.alpha.size(); ++k) v += fp.alpha[k] * mean_of(au_fields[k], c.vertices);
            const Eigen::Vector2d q0 = fp.pose.scale * (r2 * v) + Eigen::Vector2d(fp.pose.tx, fp.pose.ty);
            Eigen::Matrix<double, 2, Eigen::Dynamic> a(2, m);
            for (int j = 0; j < m; ++j) a.col(j) = fp.pose.scale * (r2 * mean_of(cols[static_cast<std::size_t>(j)], c.vertices));
            ata += t.weight * a.transpose() * a;
            atb += t.weight * a.transpose() * (t.y - q0);
        }
    }
    const double iod = iod_sum / static_cast<double>(images.size());
    ata.diagonal().array() += opt.shape_prior * iod * iod * static_cast<double>(images.size());
    Eigen::VectorXd u = ata.ldlt().solve(atb);
    for (int j = 0; j < m; ++j) u[j] = std::clamp(u[j], -opt.unit_bound, opt.unit_bound);
    PersonShape s;
    s.sigma.assign(u.data(), u.data() + n_sigma);
    s.asym.assign(u.data() + n_sigma, u.data() + m);
    if (!opt.asymmetric) s.asym.assign(asymmetric_term_names().size(), 0.0);
    return s;
}

double energy_of(const ImageProblem& prob, const Eigen::VectorXd& theta) {
    const FaceParams fp = FaceParams::from_vector(theta);
    const auto r2 = projection_rows(fp.pose);
    double e = 0;
    for (const auto& t : prob.targets) e += (predict(t, fp.pose, r2, fp.alpha) - t.y).squaredNorm();
    return e;
}

}  // namespace

ImageFit fit_image(const CandideModel& model, const PersonShape& shape, const Landmarks& lm, const AdaptOptions& opt,
                   const std::optional<Pose>& start) {
    const auto corr = correspondences(lm.markup);
    const auto au_fields = selected_fields(model, opt.aus);
    ImageProblem prob = make_problem(corr, lm, person_base(model, shape), au_fields, opt.skip_landmarks);
    FaceParams init;
    init.pose = start ? *start : estimate_head_pose(model, lm);
    init.alpha.assign(static_cast<std::size_t>(opt.aus.size()), 0.0);
    Eigen::VectorXd theta = init.to_vector();
    // Pose first (AUs held at zero by a strong prior), then everything.
    AdaptOptions pose_only = opt;
    pose_only.au_prior = 1e6;
    theta = levenberg_marquardt(prob, theta, pose_only);
    theta = levenberg_marquardt(prob, theta, opt);
    for (int r = 0; opt.robust && r < 6; ++r) {
        reweight(prob, theta);
        theta = levenberg_marquardt(prob, theta, opt);
    }
    const FaceParams fp = FaceParams::from_vector(theta);
    return {fp.pose, fp.alpha, energy_of(prob, theta)};
}

PersonFit adapt_person(const CandideModel& model, const std::vector<Landmarks>& images, const AdaptOptions& opt) {
    if (images.empty()) throw std::invalid_argument("adapt_person: no images");
    const auto corr = correspondences(images.front().markup);
    const auto au_fields = selected_fields(model, opt.aus);
    PersonShape shape;
    shape.sigma.assign(model.shape_units.size(), 0.0);
    shape.asym.assign(asymmetric_term_names().size(), 0.0);

    std::vector<ImageProblem> problems;
    std::vector<Eigen::VectorXd> theta;
    for (const auto& lm : images) {
        if (lm.markup != images.front().markup) throw std::invalid_argument("adapt_person: mixed markups");
        ImageFit f = fit_image(model, shape, lm, [&] {
            AdaptOptions o = opt;
            o.robust = false;
            return o;
        }());
        FaceParams fp{f.pose, f.alpha};
        theta.push_back(fp.to_vector());
    }
    const int rounds = opt.fit_shape ? opt.rounds : 1;
    for (int round = 0; round < rounds; ++round) {
        const Eigen::Matrix3Xd base = person_base(model, shape);
        problems.clear();
        for (std::size_t i = 0; i < images.size(); ++i) {
            problems.push_back(make_problem(corr, images[i], base, au_fields, opt.skip_landmarks));
            if (opt.robust && round > 0) reweight(problems.back(), theta[i]);
            theta[i] = levenberg_marquardt(problems.back(), theta[i], opt, 30);
            if (opt.robust) reweight(problems.back(), theta[i]);
        }
        if (opt.fit_shape) shape = solve_shape(model, corr, images, problems, theta, au_fields, opt);
    }
    // Final per-image fits on the final shape.
    PersonFit out;
    out.shape = shape;
    const Eigen::Matrix3Xd base = person_base(model, shape);
    for (std::size_t i = 0; i < images.size(); ++i) {
        ImageProblem prob = make_problem(corr, images[i], base, au_fields, opt.skip_landmarks);
        for (int r = 0; r < (opt.robust ? 4 : 1); ++r) {
            if (opt.robust) reweight(prob, theta[i]);
            theta[i] = levenberg_marquardt(prob, theta[i], opt);
        }
        const FaceParams fp = FaceParams::from_vector(theta[i]);
        for (auto& t : prob.targets) t.weight = 1;
        out.images.push_back({fp.pose, fp.alpha, energy_of(prob, theta[i])});
    }
    return out;
}

Eigen::Matrix2Xd fitted_vertices(const CandideModel& model, const PersonShape& shape, const AuSelection& aus,
                                 const ImageFit& fit) {
    Eigen::Matrix3Xd g = person_base(model, shape);
    const auto fields = selected_fields(model, aus);
    for (std::size_t k = 0; k < fields.size(); ++k) g += fit.alpha[k] * fields[k];
    return project_weak(g, fit.pose);
}

}  // namespace facecap::tracker
