// Virtual-marker similarity criteria (NCC, rank-binned mutual information, N4 + L1, derivative profiles),
// the strongest-edge search of thesis 2.4.2, and the marker error measure.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "facecap/tracker/internal/markers_detail.hpp"
#include "facecap/tracker/markers.hpp"

namespace facecap::tracker {

const char* criterion_name(MarkerCriterion c) {
    switch (c) {
        case MarkerCriterion::Ncc:
            return "ncc";
        case MarkerCriterion::MutualInfo:
            return "mi";
        case MarkerCriterion::N4L1:
            return "n4l1";
        case MarkerCriterion::Profile:
            return "profile";
    }
    return "?";
}

std::optional<MarkerCriterion> parse_criterion(std::string_view name) {
    for (auto c :
         {MarkerCriterion::Ncc, MarkerCriterion::MutualInfo, MarkerCriterion::N4L1, MarkerCriterion::Profile})
        if (name == criterion_name(c)) return c;
    return std::nullopt;
}

namespace {
void require_same_f32(const cv::Mat& a, const cv::Mat& b, const char* what) {
    if (a.type() != CV_32FC1 || b.type() != CV_32FC1 || a.size() != b.size() || a.empty())
        throw std::invalid_argument(std::string(what) +
                                    ": expected two non-empty CV_32FC1 patches of one size");
}
}  // namespace

double ncc(const cv::Mat& a, const cv::Mat& b) {
    require_same_f32(a, b, "ncc");
    const double n = static_cast<double>(a.total());
    double sa = 0, sb = 0;
    for (int y = 0; y < a.rows; ++y) {
        const float* pa = a.ptr<float>(y);
        const float* pb = b.ptr<float>(y);
        for (int x = 0; x < a.cols; ++x) sa += pa[x], sb += pb[x];
    }
    const double ma = sa / n, mb = sb / n;
    double sab = 0, saa = 0, sbb = 0;
    for (int y = 0; y < a.rows; ++y) {
        const float* pa = a.ptr<float>(y);
        const float* pb = b.ptr<float>(y);
        for (int x = 0; x < a.cols; ++x) {
            const double da = pa[x] - ma, db = pb[x] - mb;
            sab += da * db;
            saa += da * da;
            sbb += db * db;
        }
    }
    // Flat patches (less than ~1e-6 grey levels of spread) have no defined correlation.
    if (saa <= 1e-12 * n || sbb <= 1e-12 * n) return 0;
    return sab / std::sqrt(saa * sbb);
}

namespace detail {

int dense_ranks(const float* v, int n, int* out_rank) {
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int i, int j) { return v[i] < v[j] || (v[i] == v[j] && i < j); });
    int rank = -1;
    for (int k = 0; k < n; ++k) {
        const int i = order[static_cast<std::size_t>(k)];
        if (k == 0 || v[i] != v[order[static_cast<std::size_t>(k - 1)]]) ++rank;
        out_rank[i] = rank;
    }
    return rank + 1;
}

void bins_from_ranks(const int* rank, int n, int rank_count, int bins, int* out_bin,
                     std::vector<int>& scratch) {
    scratch.assign(static_cast<std::size_t>(rank_count) + 1, 0);
    for (int i = 0; i < n; ++i) ++scratch[static_cast<std::size_t>(rank[i]) + 1];
    // scratch[r] = pixels ranked below r after the prefix sum; count of r = scratch[r+1] - scratch[r].
    for (int r = 1; r <= rank_count; ++r)
        scratch[static_cast<std::size_t>(r)] += scratch[static_cast<std::size_t>(r) - 1];
    const long den = 2L * n;
    const double inv_den = 1.0 / static_cast<double>(den);
    for (int i = 0; i < n; ++i) {
        const auto r = static_cast<std::size_t>(rank[i]);
        const int below = scratch[r], count = scratch[r + 1] - scratch[r];
        // floor(bins * (2 below + count) / (2 n)): a floating estimate corrected to the exact integer
        // quotient (an integer division per pixel was most of the MI search time).
        const long num = static_cast<long>(bins) * (2L * below + count);
        long b = static_cast<long>(static_cast<double>(num) * inv_den);
        if (b * den > num) --b;
        if ((b + 1) * den <= num) ++b;
        out_bin[i] = std::min(static_cast<int>(b), bins - 1);
    }
}

MiResult mutual_information_bins(const int* a, const int* b, int n, int bins, std::vector<int>& joint) {
    const auto nb = static_cast<std::size_t>(bins);
    joint.assign(nb * nb + 2 * nb, 0);
    int* ja = joint.data() + nb * nb;
    int* jb = ja + nb;
    for (int i = 0; i < n; ++i) {
        ++joint[static_cast<std::size_t>(a[i]) * nb + static_cast<std::size_t>(b[i])];
        ++ja[a[i]];
        ++jb[b[i]];
    }
    // H = -sum (c/n) log(c/n) = log n - (1/n) sum c log c, with c log c from a table for the usual patch
    // sizes.
    static const std::vector<double> c_log_c = [] {
        std::vector<double> t(1024, 0.0);
        for (std::size_t c = 1; c < t.size(); ++c)
            t[c] = static_cast<double>(c) * std::log(static_cast<double>(c));
        return t;
    }();
    auto clogc = [&](int c) {
        return static_cast<std::size_t>(c) < c_log_c.size() ? c_log_c[static_cast<std::size_t>(c)]
                                                            : c * std::log(c);
    };
    double sa = 0, sb = 0, sab = 0;
    for (std::size_t k = 0; k < nb; ++k) sa += clogc(ja[k]), sb += clogc(jb[k]);
    for (std::size_t k = 0; k < nb * nb; ++k) sab += clogc(joint[k]);
    const double log_n = std::log(static_cast<double>(n)), inv_n = 1.0 / n;
    MiResult r;
    r.h_a = log_n - sa * inv_n;
    r.h_b = log_n - sb * inv_n;
    const double h_ab = log_n - sab * inv_n;
    r.mi = r.h_a + r.h_b - h_ab;  // I = H(A) + H(B) - H(A,B), thesis 2.3.1
    return r;
}

double parabolic_peak(double left, double centre, double right) {
    const double curvature = left - 2 * centre + right;
    if (!(curvature < 0)) return 0;  // not a strict maximum: no refinement
    return std::clamp(0.5 * (left - right) / curvature, -0.5, 0.5);
}

}  // namespace detail

double mutual_information(const cv::Mat& a, const cv::Mat& b, int bins) {
    require_same_f32(a, b, "mutual_information");
    if (bins < 2) throw std::invalid_argument("mutual_information: need at least 2 bins");
    const cv::Mat ca = a.clone(), cb = b.clone();  // continuous copies
    const int n = static_cast<int>(a.total());
    std::vector<int> ra(static_cast<std::size_t>(n)), rb(ra.size()), ba(ra.size()), bb(ra.size()), scratch;
    const int ka = detail::dense_ranks(ca.ptr<float>(), n, ra.data());
    const int kb = detail::dense_ranks(cb.ptr<float>(), n, rb.data());
    detail::bins_from_ranks(ra.data(), n, ka, bins, ba.data(), scratch);
    detail::bins_from_ranks(rb.data(), n, kb, bins, bb.data(), scratch);
    return detail::mutual_information_bins(ba.data(), bb.data(), n, bins, scratch).mi;
}

cv::Mat n4_filter(const cv::Mat& img) {
    if (img.type() != CV_32FC1 || img.rows < 3 || img.cols < 3)
        throw std::invalid_argument("n4_filter: expected a CV_32FC1 image of at least 3 x 3");
    cv::Mat out(img.rows - 2, img.cols - 2, CV_32FC1);
    for (int y = 1; y + 1 < img.rows; ++y) {
        const float* up = img.ptr<float>(y - 1);
        const float* mid = img.ptr<float>(y);
        const float* down = img.ptr<float>(y + 1);
        float* o = out.ptr<float>(y - 1);
        for (int x = 1; x + 1 < img.cols; ++x)
            o[x - 1] = 4 * mid[x] - up[x] - mid[x - 1] - mid[x + 1] - down[x];
    }
    return out;
}

Eigen::VectorXd normalized_derivative_profile(const Eigen::VectorXd& grey) {
    if (grey.size() < 2)
        throw std::invalid_argument("normalized_derivative_profile: need at least 2 samples");
    const Eigen::Index m = grey.size() - 1;
    Eigen::VectorXd d = grey.tail(m) - grey.head(m);
    return d / (d.cwiseAbs().sum() + static_cast<double>(m));
}

std::optional<double> strongest_edge(const cv::Mat& frame, const Eigen::Vector2d& p, const Eigen::Vector2d& u,
                                     int half) {
    if (frame.type() != CV_8UC1 || frame.empty())
        throw std::invalid_argument("strongest_edge: expected CV_8UC1");
    if (half < 1 || !(u.norm() > 0))
        throw std::invalid_argument("strongest_edge: need half >= 1 and a direction");
    const Eigen::Vector2d dir = u.normalized();
    std::vector<double> g;
    for (int t = -half; t <= half; ++t) {
        const Eigen::Vector2d q = p + t * dir;
        const double fx = std::floor(q.x()), fy = std::floor(q.y());
        if (fx < 0 || fy < 0 || fx + 1 > frame.cols - 1 || fy + 1 > frame.rows - 1) return std::nullopt;
        const int x = static_cast<int>(fx), y = static_cast<int>(fy);
        const double ax = q.x() - fx, ay = q.y() - fy;
        const double top = (1 - ax) * frame.at<uchar>(y, x) + ax * frame.at<uchar>(y, x + 1);
        const double bottom = (1 - ax) * frame.at<uchar>(y + 1, x) + ax * frame.at<uchar>(y + 1, x + 1);
        g.push_back((1 - ay) * top + ay * bottom);
    }
    // |dg_k| sits between samples k and k+1, i.e. at t = k - half + 1/2.
    std::vector<double> d(g.size() - 1);
    for (std::size_t k = 0; k + 1 < g.size(); ++k) d[k] = std::abs(g[k + 1] - g[k]);
    const auto best = static_cast<std::size_t>(std::max_element(d.begin(), d.end()) - d.begin());
    if (d[best] <= 0) return std::nullopt;
    double t = static_cast<double>(best) - half + 0.5;
    if (best > 0 && best + 1 < d.size()) t += detail::parabolic_peak(d[best - 1], d[best], d[best + 1]);
    return t;
}

MarkerFrameError marker_error(const std::vector<Eigen::Vector2d>& tracked, const Landmarks& truth,
                              const std::vector<int>& indices) {
    if (tracked.size() != indices.size())
        throw std::invalid_argument("marker_error: " + std::to_string(tracked.size()) +
                                    " tracked points for " + std::to_string(indices.size()) + " indices");
    const int n = static_cast<int>(truth.points.size());
    auto point = [&](int i) -> const Eigen::Vector2d& {
        if (i < 0 || i >= n)
            throw std::invalid_argument("marker_error: point index " + std::to_string(i) + " outside the " +
                                        std::to_string(n) + " ground-truth points");
        return truth.points[static_cast<std::size_t>(i)];
    };
    // Normalisation as error_measure.hpp: the ground-truth outer eye corners.
    const auto& table = semantic_points();
    auto find = [&](const char* name) {
        for (const auto& p : table)
            if (std::string_view(p.name) == name) return markup_index(p, truth.markup);
        return -1;
    };
    MarkerFrameError e;
    e.interocular_px = (point(find("right_eye_outer")) - point(find("left_eye_outer"))).norm();
    if (!(e.interocular_px > 0))
        throw std::invalid_argument("marker_error: ground-truth outer eye corners coincide");
    double sum = 0;
    for (std::size_t k = 0; k < indices.size(); ++k) {
        const double d = (tracked[k] - point(indices[k])).norm() / e.interocular_px;
        e.point_error.push_back(d);
        sum += d;
        e.max_error = std::max(e.max_error, d);
    }
    e.error = indices.empty() ? 0 : sum / static_cast<double>(indices.size());
    return e;
}

std::vector<int> parse_point_subset(std::string_view spec, Markup markup) {
    const int n = markup_point_count(markup);
    std::vector<int> out;
    if (spec == "all") {
        for (int i = 0; i < n; ++i) out.push_back(i);
        return out;
    }
    auto by_names = [&](std::initializer_list<std::string_view> names) {
        for (auto name : names)
            for (const auto& p : semantic_points())
                if (p.name == name && markup_index(p, markup) >= 0) out.push_back(markup_index(p, markup));
    };
    if (spec == "eye-corners") {
        by_names({"right_eye_outer", "right_eye_inner", "left_eye_outer", "left_eye_inner"});
        return out;
    }
    if (spec == "scored") {
        for (const auto& p : semantic_points())
            if (p.scored && markup_index(p, markup) >= 0) out.push_back(markup_index(p, markup));
        return out;
    }
    std::size_t pos = 0;
    const std::string s(spec);
    while (pos <= s.size()) {
        const std::size_t c = std::min(s.find(',', pos), s.size());
        const std::string item = s.substr(pos, c - pos);
        std::size_t used = 0;
        int v = -1;
        try {
            v = std::stoi(item, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (item.empty() || used != item.size())
            throw std::invalid_argument("point subset '" + s + "': '" + item +
                                        "' is not an index (use all, scored, eye-corners or a comma list)");
        if (v < 0 || v >= n)
            throw std::invalid_argument("point subset '" + s + "': index " + item + " outside 0.." +
                                        std::to_string(n - 1) + " of " + markup_name(markup));
        if (std::find(out.begin(), out.end(), v) != out.end())
            throw std::invalid_argument("point subset '" + s + "': index " + item + " repeated");
        out.push_back(v);
        pos = c + 1;
    }
    return out;
}

}  // namespace facecap::tracker
