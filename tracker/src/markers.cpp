// MarkerTracker: frame-to-frame search of skin-texture virtual markers over a square displacement window.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>

#include "facecap/tracker/internal/markers_detail.hpp"
#include "facecap/tracker/markers.hpp"

namespace facecap::tracker {

// Per-marker reference: the patch (or its N4 / rank bins) and the profile model.
struct MarkerTracker::Marker {
    cv::Mat ref;                // CV_32F (patch + 2) square around the reference position
    cv::Mat ref_core;           // the central patch x patch view of ref (Ncc, MutualInfo)
    cv::Mat ref_n4;             // N4 of ref: patch x patch (N4L1)
    double ref_n4_abs = 0;      // sum |ref_n4|
    std::vector<int> ref_bins;  // MutualInfo: rank bins of ref_core, row-major
    // Profile model: running sums of the learned samples, and the mean / inverse covariance they give.
    Eigen::VectorXd sum;
    Eigen::MatrixXd sum_outer;
    int samples = 0;
    Eigen::VectorXd mean;
    Eigen::MatrixXd inv_cov;

    void set_reference(const cv::Mat& frame, const Eigen::Vector2d& p, const MarkerOptions& o);
    void add_profile_sample(const Eigen::VectorXd& f, const MarkerOptions& o);
};

MarkerTracker::~MarkerTracker() = default;
MarkerTracker::MarkerTracker(MarkerTracker&&) noexcept = default;
MarkerTracker& MarkerTracker::operator=(MarkerTracker&&) noexcept = default;

MarkerTracker::MarkerTracker(MarkerOptions options) : options_(options) {
    const auto& o = options_;
    if (o.patch_size < 3 || o.patch_size % 2 == 0)
        throw std::invalid_argument("MarkerOptions: patch_size must be odd and >= 3, got " +
                                    std::to_string(o.patch_size));
    if (o.search_size <= o.patch_size || o.search_size % 2 == 0)
        throw std::invalid_argument(
            "MarkerOptions: search_size must be odd and larger than patch_size, got " +
            std::to_string(o.search_size));
    if (o.mi_bins < 2 || o.mi_bins > 64)
        throw std::invalid_argument("MarkerOptions: mi_bins must be 2..64, got " + std::to_string(o.mi_bins));
    if (o.profile_length < 3 || o.profile_length % 2 == 0)
        throw std::invalid_argument("MarkerOptions: profile_length must be odd and >= 3, got " +
                                    std::to_string(o.profile_length));
    if (o.profile_learn_frames < 1)
        throw std::invalid_argument("MarkerOptions: profile_learn_frames must be >= 1");
    if (!(o.profile_shrinkage > 0 && o.profile_shrinkage <= 1))
        throw std::invalid_argument("MarkerOptions: profile_shrinkage must be in (0, 1]");
}

namespace {

struct Geometry {
    int reach;    // max displacement per axis: (search - patch) / 2
    int support;  // half-size of what a candidate reads around its centre
    int half;     // region half-size: reach + support
};

Geometry geometry(const MarkerOptions& o) {
    Geometry g;
    g.reach = (o.search_size - o.patch_size) / 2;
    const int patch_support = o.patch_size / 2 + (o.criterion == MarkerCriterion::N4L1 ? 1 : 0);
    const int profile_support = o.profile_length / 2;
    g.support = o.criterion == MarkerCriterion::Profile ? profile_support : patch_support;
    g.half = g.reach + g.support;
    return g;
}

// Whether the square of half-size `half` around p, read bilinearly, lies inside the image.
bool inside(const Eigen::Vector2d& p, int half, cv::Size size) {
    const double fx = std::floor(p.x()), fy = std::floor(p.y());
    return fx - half >= 0 && fy - half >= 0 && fx + half + 1 <= size.width - 1 &&
           fy + half + 1 <= size.height - 1;
}

cv::Mat sample_square(const cv::Mat& frame, const Eigen::Vector2d& p, int half) {
    cv::Mat out;
    cv::getRectSubPix(frame, cv::Size(2 * half + 1, 2 * half + 1),
                      cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())), out, CV_32F);
    return out;
}

// The profile feature at (cx, cy) of a CV_32F region: horizontal then vertical normalised derivative profile.
Eigen::VectorXd profile_feature(const cv::Mat& region, int cx, int cy, int length) {
    const int h = length / 2;
    Eigen::VectorXd gh(length), gv(length);
    for (int t = -h; t <= h; ++t) {
        gh(t + h) = region.at<float>(cy, cx + t);
        gv(t + h) = region.at<float>(cy + t, cx);
    }
    Eigen::VectorXd f(2 * (length - 1));
    f << normalized_derivative_profile(gh), normalized_derivative_profile(gv);
    return f;
}

}  // namespace

int MarkerTracker::margin() const {
    return geometry(options_).half + 1;
}

void MarkerTracker::Marker::set_reference(const cv::Mat& frame, const Eigen::Vector2d& p,
                                          const MarkerOptions& o) {
    const int n = o.patch_size;
    ref = sample_square(frame, p, n / 2 + 1);
    ref_core = ref(cv::Rect(1, 1, n, n));
    if (o.criterion == MarkerCriterion::N4L1) {
        ref_n4 = n4_filter(ref);
        ref_n4_abs = cv::norm(ref_n4, cv::NORM_L1);
    } else if (o.criterion == MarkerCriterion::MutualInfo) {
        const cv::Mat core = ref_core.clone();
        std::vector<int> rank(core.total()), scratch;
        const int k = detail::dense_ranks(core.ptr<float>(), n * n, rank.data());
        ref_bins.resize(core.total());
        detail::bins_from_ranks(rank.data(), n * n, k, o.mi_bins, ref_bins.data(), scratch);
    }
}

void MarkerTracker::Marker::add_profile_sample(const Eigen::VectorXd& f, const MarkerOptions& o) {
    if (samples == 0) {
        sum = Eigen::VectorXd::Zero(f.size());
        sum_outer = Eigen::MatrixXd::Zero(f.size(), f.size());
    }
    sum += f;
    sum_outer += f * f.transpose();
    ++samples;
    const double count = samples;
    mean = sum / count;
    const Eigen::MatrixXd cov = sum_outer / count - mean * mean.transpose();
    const double dim = static_cast<double>(f.size());
    // Few samples for a dim x dim covariance (25 frames for 28 entries by default): shrink towards a scaled
    // identity whose variance never drops below a floor (half the mean |entry| of a normalised profile,
    // squared), so that a single sample gives a plain Euclidean distance.
    const double floor_var = 0.25 / ((o.profile_length - 1.0) * (o.profile_length - 1.0));
    const double iso = std::max(cov.trace() / dim, floor_var);
    const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(f.size(), f.size());
    const Eigen::MatrixXd c = (1 - o.profile_shrinkage) * cov + o.profile_shrinkage * iso * identity;
    inv_cov = c.ldlt().solve(identity);
}

void MarkerTracker::init(const cv::Mat& frame, const std::vector<Eigen::Vector2d>& points) {
    if (frame.empty() || frame.type() != CV_8UC1)
        throw std::invalid_argument("MarkerTracker::init: expected a non-empty CV_8UC1 frame");
    size_ = frame.size();
    frames_ = 1;
    points_ = points;
    status_.assign(points.size(), MarkerStatus{});
    markers_.assign(points.size(), Marker{});
    const Geometry g = geometry(options_);
    for (std::size_t i = 0; i < points.size(); ++i) {
        MarkerStatus& st = status_[i];
        st.position = points[i];
        st.confidence = 1;
        if (!std::isfinite(points[i].x()) || !std::isfinite(points[i].y()) ||
            !inside(points[i], g.half, size_)) {
            st.lost = true;
            st.confidence = 0;
            continue;
        }
        if (options_.criterion == MarkerCriterion::Profile) {
            const cv::Mat region = sample_square(frame, points[i], g.support);
            markers_[i].add_profile_sample(
                profile_feature(region, g.support, g.support, options_.profile_length), options_);
        } else {
            markers_[i].set_reference(frame, points[i], options_);
        }
    }
}

std::vector<MarkerStatus> MarkerTracker::track(const cv::Mat& frame) {
    if (frame.empty() || frame.type() != CV_8UC1)
        throw std::invalid_argument("MarkerTracker::track: expected a non-empty CV_8UC1 frame");
    if (frame.size() != size_)
        throw std::invalid_argument("MarkerTracker::track: frame is " + std::to_string(frame.cols) + "x" +
                                    std::to_string(frame.rows) + ", the init frame was " +
                                    std::to_string(size_.width) + "x" + std::to_string(size_.height));
    const MarkerOptions& o = options_;
    const Geometry g = geometry(o);
    const int side = 2 * g.reach + 1;
    const int p = o.patch_size;
    const int np = p * p;
    std::vector<double> surface(static_cast<std::size_t>(side * side));
    // Scratch reused over markers and candidates.
    std::vector<int> region_rank, cand_rank(static_cast<std::size_t>(np)),
        cand_bins(static_cast<std::size_t>(np)), scratch, joint;

    for (std::size_t i = 0; i < points_.size(); ++i) {
        MarkerStatus& st = status_[i];
        st.displacement.setZero();
        if (st.lost) continue;
        if (!inside(points_[i], g.half, size_)) {
            st.lost = true;
            st.confidence = 0;
            continue;
        }
        Marker& m = markers_[i];
        // The search region, resampled so that its centre is exactly the current sub-pixel position: every
        // candidate is then an integer offset inside it.
        const cv::Mat region = sample_square(frame, points_[i], g.half);
        cv::Mat region_n4;
        int rank_count = 0;
        if (o.criterion == MarkerCriterion::N4L1) region_n4 = n4_filter(region);
        if (o.criterion == MarkerCriterion::MutualInfo) {
            region_rank.resize(region.total());
            rank_count = detail::dense_ranks(region.ptr<float>(), static_cast<int>(region.total()),
                                             region_rank.data());
        }
        // score(): larger is better for every criterion (L1 and d^2 negated); raw value kept for the status.
        auto raw_score = [&](int dx, int dy, double& confidence) -> double {
            const int cx = g.half + dx, cy = g.half + dy;  // candidate centre in region coordinates
            switch (o.criterion) {
                case MarkerCriterion::Ncc: {
                    const double r = ncc(m.ref_core, region(cv::Rect(cx - p / 2, cy - p / 2, p, p)));
                    confidence = std::max(r, 0.0);
                    return r;
                }
                case MarkerCriterion::MutualInfo: {
                    const int stride = region.cols;
                    for (int y = 0; y < p; ++y)
                        for (int x = 0; x < p; ++x)
                            cand_rank[static_cast<std::size_t>(y * p + x)] =
                                region_rank[static_cast<std::size_t>((cy - p / 2 + y) * stride + cx - p / 2 +
                                                                     x)];
                    detail::bins_from_ranks(cand_rank.data(), np, rank_count, o.mi_bins, cand_bins.data(),
                                            scratch);
                    const auto r = detail::mutual_information_bins(m.ref_bins.data(), cand_bins.data(), np,
                                                                   o.mi_bins, joint);
                    const double h = std::min(r.h_a, r.h_b);
                    confidence = h > 0 ? std::clamp(r.mi / h, 0.0, 1.0) : 0;
                    return r.mi;
                }
                case MarkerCriterion::N4L1: {
                    // region_n4 lost the region's 1-pixel rim: candidate centre (cx, cy) is (cx-1, cy-1)
                    // there.
                    const cv::Mat cand = region_n4(cv::Rect(cx - 1 - p / 2, cy - 1 - p / 2, p, p));
                    const double l1 = cv::norm(m.ref_n4, cand, cv::NORM_L1);
                    const double total = m.ref_n4_abs + cv::norm(cand, cv::NORM_L1);
                    confidence = total > 0 ? 1 - l1 / total : 0;
                    return l1;
                }
                case MarkerCriterion::Profile: {
                    const Eigen::VectorXd diff = profile_feature(region, cx, cy, o.profile_length) - m.mean;
                    const double d2 = diff.dot(m.inv_cov * diff);
                    confidence = std::exp(-d2 / (2.0 * static_cast<double>(diff.size())));
                    return d2;
                }
            }
            return 0;
        };
        const bool minimise = o.criterion == MarkerCriterion::N4L1 || o.criterion == MarkerCriterion::Profile;
        int best_dx = 0, best_dy = 0;
        double best = -INFINITY, best_raw = 0, best_conf = 0;
        for (int dy = -g.reach; dy <= g.reach; ++dy) {
            for (int dx = -g.reach; dx <= g.reach; ++dx) {
                double conf = 0;
                const double raw = raw_score(dx, dy, conf);
                const double s = minimise ? -raw : raw;
                surface[static_cast<std::size_t>((dy + g.reach) * side + dx + g.reach)] = s;
                // Ties go to the smaller displacement (the prior: markers move little between frames).
                const bool better =
                    s > best || (s == best && dx * dx + dy * dy < best_dx * best_dx + best_dy * best_dy);
                if (better) best = s, best_raw = raw, best_conf = conf, best_dx = dx, best_dy = dy;
            }
        }
        Eigen::Vector2d step(best_dx, best_dy);
        if (o.subpixel) {
            auto at = [&](int dx, int dy) {
                return surface[static_cast<std::size_t>((dy + g.reach) * side + dx + g.reach)];
            };
            const bool interior_x = std::abs(best_dx) < g.reach, interior_y = std::abs(best_dy) < g.reach;
            bool done = false;
            if (interior_x && interior_y) {
                // Least-squares paraboloid a + b x + c y + dxx x^2 + e x y + dyy y^2 over the 3 x 3
                // neighbourhood; its vertex, if it is a maximum within one pixel. Fitting the cross term
                // matters: per-axis parabolas were biased by up to 0.3 px on diagonal NCC peaks
                // (docs/markers.md).
                double s3[3][3];
                for (int v = -1; v <= 1; ++v)
                    for (int u = -1; u <= 1; ++u) s3[v + 1][u + 1] = at(best_dx + u, best_dy + v);
                double b = 0, c = 0, dxx = 0, dyy = 0, e = 0;
                for (int v = -1; v <= 1; ++v) {
                    b += (s3[v + 1][2] - s3[v + 1][0]) / 6;
                    dxx += (s3[v + 1][2] - 2 * s3[v + 1][1] + s3[v + 1][0]) / 6;
                }
                for (int u = -1; u <= 1; ++u) {
                    c += (s3[2][u + 1] - s3[0][u + 1]) / 6;
                    dyy += (s3[2][u + 1] - 2 * s3[1][u + 1] + s3[0][u + 1]) / 6;
                }
                e = (s3[2][2] - s3[2][0] - s3[0][2] + s3[0][0]) / 4;
                const double det = 4 * dxx * dyy - e * e;
                if (dxx < 0 && det > 0) {
                    const double ux = (-2 * dyy * b + e * c) / det, uy = (-2 * dxx * c + e * b) / det;
                    if (std::abs(ux) <= 1 && std::abs(uy) <= 1) {
                        step += Eigen::Vector2d(ux, uy);
                        done = true;
                    }
                }
            }
            if (!done && interior_x)
                step.x() += detail::parabolic_peak(at(best_dx - 1, best_dy), best, at(best_dx + 1, best_dy));
            if (!done && interior_y)
                step.y() += detail::parabolic_peak(at(best_dx, best_dy - 1), best, at(best_dx, best_dy + 1));
        }
        points_[i] += step;
        st.position = points_[i];
        st.displacement = step;
        st.score = best_raw;
        st.confidence = best_conf;

        // Reference update for the next frame.
        if (o.criterion == MarkerCriterion::Profile) {
            if (m.samples < o.profile_learn_frames) {
                const cv::Mat at_new = sample_square(frame, points_[i], g.support);
                m.add_profile_sample(profile_feature(at_new, g.support, g.support, o.profile_length), o);
            }
        } else if (o.update == TemplateUpdate::EveryFrame) {
            m.set_reference(frame, points_[i], o);
        }
    }
    ++frames_;
    return status_;
}

}  // namespace facecap::tracker
