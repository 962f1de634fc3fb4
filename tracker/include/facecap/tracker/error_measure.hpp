// The error measure of ../shared/eval/points.yaml: mean semantic-point distance / ground-truth outer-eye distance.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "facecap/tracker/landmarks.hpp"

namespace facecap::tracker {

struct FrameScore {
    bool fitted = false;             // false: no fit for this frame (counts as a failure)
    double error = 0;                // mean point distance / inter-ocular distance
    double interocular_px = 0;       // ground-truth outer eye corner distance
    std::vector<double> point_error;  // per scored point (same order as scored_points()), normalised
};

// The scored semantic points for a markup: those with an index in it and one CANDIDE-3 vertex
// (15 for fgnet68; pupils and nostrils are not scored).
std::vector<const SemanticPoint*> scored_points(Markup markup);

// `vertices`: 2 x 113 image positions of the fitted CANDIDE-3 vertices, or nullptr for "no fit".
FrameScore score_frame(const Eigen::Matrix2Xd* vertices, const Landmarks& truth);

struct ErrorSummary {
    int frames = 0;   // frames scored, fitted or not
    int missing = 0;  // frames with no fit
    double mean = 0, median = 0, p90 = 0, max = 0;  // over fitted frames
    int over05 = 0, over08 = 0, over10 = 0;         // fitted frames with error > 0.05 / 0.08 / 0.10
};
ErrorSummary summarize(const std::vector<FrameScore>& scores);

}  // namespace facecap::tracker
