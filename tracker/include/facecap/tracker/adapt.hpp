// Fitting CANDIDE-3 to landmarks (the training-image tool of thesis 3.2/4.2.3/4.2.4): pose, AUs per image,
// one static shape per person.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/landmarks.hpp"

namespace facecap::tracker {

// A landmark <-> model correspondence: the mean of `vertices` should land on landmark `landmark`.
struct Correspondence {
    std::string name;
    int landmark;
    std::vector<int> vertices;
    double weight;
    bool scored;  // one of the error measure's points
};
// The semantic points of points.yaml with a CANDIDE-3 vertex, plus the eyelid mid-points of the markup.
std::vector<Correspondence> correspondences(Markup markup);

// A person's static shape: the 14 CANDIDE-3 shape units plus person-specific asymmetric terms that the
// symmetric units cannot express (chin sideways, mouth tilt, brow tilt), stored in the model bundle.
struct PersonShape {
    std::vector<double> sigma;  // one per model shape unit
    std::vector<double> asym;   // one per asymmetric_terms() entry
};
// The asymmetric shape terms as dense displacement fields (3 x 113 each, model units per unit).
std::vector<Eigen::Matrix3Xd> asymmetric_terms(const CandideModel& model);
const std::vector<std::string>& asymmetric_term_names();
// g-bar + S sigma + asymmetric terms (3 x 113).
Eigen::Matrix3Xd person_base(const CandideModel& model, const PersonShape& shape);

struct AdaptOptions {
    AuSelection aus;                // animation units fitted per image
    bool fit_shape = true;          // fit sigma (and asym) jointly over the person's images
    bool asymmetric = true;         // include the asymmetric person terms
    bool robust = true;             // minimise the sum of distances (IRLS) rather than of squares
    double unit_bound = 1.5;        // |sigma|, |asym| and |alpha| limits
    double shape_prior = 0.0002;     // ridge weight on sigma/asym, relative to the inter-ocular distance
    double au_prior = 0.002;        // ridge weight on alpha
    int rounds = 12;                // alternations between per-image fits and the shape solve
    std::vector<int> skip_landmarks;  // landmarks left out of the fit (leave-one-point-out)
};

struct ImageFit {
    Pose pose;
    std::vector<double> alpha;  // per selected AU
    double energy = 0;          // thesis 4.2.4: sum of squared point distances, pixels^2
};

struct PersonFit {
    PersonShape shape;
    std::vector<ImageFit> images;
};

// Thesis 4.2.3: roll from the eye corners, yaw from the face-edge asymmetry at eye, nose and mouth
// height (where the markup has a jaw contour), scale and translation from the eye and mouth positions.
Pose estimate_head_pose(const CandideModel& model, const Landmarks& lm);

// Fits one person: all images share one PersonShape. Throws std::invalid_argument on empty input.
PersonFit adapt_person(const CandideModel& model, const std::vector<Landmarks>& images, const AdaptOptions& opt);

// Fits pose and AUs of one image with the person's shape fixed (used by `track --init landmarks`).
ImageFit fit_image(const CandideModel& model, const PersonShape& shape, const Landmarks& lm,
                   const AdaptOptions& opt, const std::optional<Pose>& start = std::nullopt);

// Image positions (2 x 113) of a fit.
Eigen::Matrix2Xd fitted_vertices(const CandideModel& model, const PersonShape& shape, const AuSelection& aus,
                                 const ImageFit& fit);

}  // namespace facecap::tracker
