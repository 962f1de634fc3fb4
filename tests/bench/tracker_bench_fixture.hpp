// Shared state of the tracker benchmarks: real Talking Face frames, a bundle (trained here or FACECAP_MODEL),
// the landmark start, the conventional baseline tracker (per-triangle cv::warpAffine + dense Eigen).
#pragma once

#include "facecap/tracker/internal/kernels.hpp"

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/tracker.hpp"

namespace facecap::bench {

std::string data_dir();

struct TrackerBench {
    tracker::ModelBundle bundle;
    std::string bundle_source;                   // "trained 0:500:20" or the FACECAP_MODEL path
    std::vector<cv::Mat> frames;                 // franck_00000 .. (FACECAP_BENCH_FRAMES, default 100)
    std::vector<tracker::Landmarks> truth;       // their .pts
    tracker::FaceParams start;                   // landmark fit of the first frame
    std::vector<tracker::FaceParams> reference;  // float-reference result of each frame (tracked from start)
    static const TrackerBench& get();
};

// Trains the bench bundle exactly as `facecap adapt --frames 0:500:20` + `facecap train` (defaults) would.
tracker::ModelBundle train_talking_face_bundle(const std::string& data);

// Fixed: the best ISA's kernels (tracker::internal::best_isa()); FixedScalar, FixedSse2, FixedNeon: that ISA's.
enum class Kind { Baseline, Float, Fixed, FixedScalar, FixedSse2, FixedNeon };
const char* to_string(Kind k);
bool is_fixed(Kind k);
// The ISA of a fixed kind.
tracker::internal::Isa isa_of(Kind k);
// Empty when the kind cannot run on this CPU (FixedSse2 off x86-64, FixedNeon off aarch64).
std::unique_ptr<tracker::Tracker> make_bench_tracker(const tracker::ModelBundle& b, Kind k);
std::unique_ptr<tracker::Tracker> make_baseline_tracker(const tracker::ModelBundle& b);

// The baseline's pieces, for the per-stage benchmarks.
class BaselineWarp {
  public:
    explicit BaselineWarp(const tracker::ViewModel& view);
    // Per-triangle cv::warpAffine on its bounding box, copied through its mask, then gathered in mask order.
    void warp(const cv::Mat& frame, const Eigen::Matrix2Xd& src_vertices, Eigen::VectorXf& j);

  private:
    struct Tri {
        int a, b, c;
        cv::Rect box;
        cv::Mat mask;  // CV_8UC1 over box: the pixels this triangle owns
    };
    const tracker::ViewModel& view_;
    std::vector<Tri> tris_;
    cv::Mat normalized_, patch_;
    std::vector<int> gather_;  // mask index -> offset in normalized_
};

// r = (j - x-bar) - X X^T (j - x-bar) with preallocated dense Eigen products; returns ||r||^2.
double baseline_error(const tracker::TextureModel& t, const Eigen::VectorXf& j, Eigen::VectorXf& d,
                      Eigen::VectorXf& c, Eigen::VectorXf& r);

}  // namespace facecap::bench
