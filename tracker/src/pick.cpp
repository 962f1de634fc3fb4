// Frame picking for enrolment: blur rejection and farthest-point sampling.
#include "facecap/tracker/pick.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace facecap::tracker {

double sharpness(const cv::Mat& frame, const cv::Rect& roi) {
    if (frame.empty() || frame.type() != CV_8UC1)
        throw std::invalid_argument("sharpness: the frame must be a non-empty CV_8UC1 image");
    cv::Rect r = roi.area() > 0 ? (roi & cv::Rect(0, 0, frame.cols, frame.rows))
                                : cv::Rect(0, 0, frame.cols, frame.rows);
    if (r.width < 3 || r.height < 3) r = cv::Rect(0, 0, frame.cols, frame.rows);
    cv::Mat lap;
    cv::Laplacian(frame(r), lap, CV_32F, 1);
    cv::Scalar mean, dev;
    cv::meanStdDev(lap, mean, dev);
    return dev[0] * dev[0];
}

Eigen::VectorXd appearance_descriptor(const cv::Mat& frame) {
    if (frame.empty() || frame.type() != CV_8UC1)
        throw std::invalid_argument("appearance_descriptor: the frame must be a non-empty CV_8UC1 image");
    cv::Mat small;
    cv::resize(frame, small, cv::Size(16, 12), 0, 0, cv::INTER_AREA);
    Eigen::VectorXd d(16 * 12);
    for (int y = 0; y < 12; ++y)
        for (int x = 0; x < 16; ++x) d[y * 16 + x] = small.at<std::uint8_t>(y, x);
    d.array() -= d.mean();
    const double n = d.norm();
    if (n > 0) d /= n;
    return d;
}

PickResult pick_frames(const std::vector<Eigen::VectorXd>& desc, const std::vector<double>& sharp,
                       const PickOptions& opt) {
    if (desc.size() != sharp.size())
        throw std::invalid_argument("pick_frames: one sharpness per descriptor is needed");
    PickResult res;
    const std::size_t n = desc.size();
    res.blurred.assign(n, false);
    if (n == 0 || opt.count <= 0) return res;
    for (const auto& d : desc)
        if (d.size() != desc.front().size())
            throw std::invalid_argument("pick_frames: descriptors of different lengths");

    std::vector<double> s = sharp;
    std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n / 2), s.end());
    res.median_sharpness = s[n / 2];
    std::vector<std::size_t> ok;
    for (std::size_t i = 0; i < n; ++i) {
        res.blurred[i] = !(sharp[i] >= opt.min_sharpness_ratio * res.median_sharpness);
        if (!res.blurred[i]) ok.push_back(i);
    }
    if (ok.empty()) return res;

    // z-score every dimension over the sharp frames (a constant dimension is left out).
    const Eigen::Index dims = desc.front().size();
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(dims), var = Eigen::VectorXd::Zero(dims);
    for (std::size_t i : ok) mean += desc[i];
    mean /= static_cast<double>(ok.size());
    for (std::size_t i : ok) var += (desc[i] - mean).cwiseAbs2();
    var /= static_cast<double>(ok.size());
    Eigen::VectorXd inv(dims);
    for (Eigen::Index k = 0; k < dims; ++k) inv[k] = var[k] > 1e-18 ? 1 / std::sqrt(var[k]) : 0.0;
    std::vector<Eigen::VectorXd> z;
    z.reserve(ok.size());
    for (std::size_t i : ok) z.push_back((desc[i] - mean).cwiseProduct(inv));

    std::size_t first = 0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < z.size(); ++k)
        if (z[k].squaredNorm() < best) best = z[k].squaredNorm(), first = k;
    std::vector<double> dist(z.size(), std::numeric_limits<double>::infinity());
    std::vector<bool> taken(z.size(), false);
    std::size_t cur = first;
    const std::size_t want = std::min<std::size_t>(static_cast<std::size_t>(opt.count), z.size());
    while (true) {
        taken[cur] = true;
        res.picked.push_back(static_cast<int>(ok[cur]));
        if (res.picked.size() >= want) break;
        std::size_t far = 0;
        double far_d = -1;
        for (std::size_t k = 0; k < z.size(); ++k) {
            if (taken[k]) continue;
            dist[k] = std::min(dist[k], (z[k] - z[cur]).squaredNorm());
            if (dist[k] > far_d) far_d = dist[k], far = k;
        }
        cur = far;
    }
    return res;
}

}  // namespace facecap::tracker
