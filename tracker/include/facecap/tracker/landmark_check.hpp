// Whether landmarks can belong to an image (issue 22: absurd .pts coordinates, coincident points).
#pragma once

#include <string>

#include "facecap/tracker/landmarks.hpp"

namespace facecap::tracker {

// The points must belong to an image of that size: each within half an image of its border, and spread
// (RMS distance from their centroid at least 1 px, so a fit has a scale). Throws InputError naming the point.
void check_landmarks(const Landmarks& lm, const std::string& source, int image_width, int image_height);

}  // namespace facecap::tracker
