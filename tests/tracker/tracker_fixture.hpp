// A Talking Face model bundle trained once per test process from the real data (adapt 0:500:20, train).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/landmarks.hpp"

namespace facecap::test {

std::string talking_face_image(int i);
std::string talking_face_points(int i);
cv::Mat talking_face_frame(int i);

struct TalkingFaceTraining {
    std::string wfm_text;
    tracker::CandideModel model;
    tracker::AuSelection aus;
    tracker::PersonFit fit;
    std::vector<int> frames;  // 0, 20, ..., 480
    std::vector<tracker::TrainingSample> samples;
    tracker::ModelBundle bundle;
};
// Built on first use (a few seconds); FACECAP_REQUIRE_DATA must have been checked by the caller.
const TalkingFaceTraining& talking_face_training();
tracker::BundleOptions talking_face_bundle_options();

}  // namespace facecap::test
