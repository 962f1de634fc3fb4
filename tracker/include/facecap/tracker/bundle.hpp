// The model bundle (.fcm): everything the tracker needs, versioned little-endian binary with a CRC-32.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/quantized.hpp"
#include "facecap/tracker/training.hpp"

namespace facecap::tracker {

inline constexpr std::uint32_t kBundleMagic = 0x4D434346;  // "FCCM" little-endian
inline constexpr std::uint32_t kBundleVersion = 1;

struct ModelBundle {
    std::string name;        // actor or model name
    std::string created;     // ISO 8601 UTC, set by the writer's caller
    std::string wfm_text;    // the CANDIDE-3 geometry it was trained with (the unit needs no .wfm)
    CandideModel model;      // parsed from wfm_text on load
    std::string aus;         // tracked animation units, comma-separated keys
    AuSelection selection;   // parsed from aus on load
    PersonShape shape;       // the person's static shape
    FaceParams mean_params;  // mean pose and AUs of the training images (a recovery start)
    StepSizes steps;         // as trained (also the tracker's parameter scales)
    std::vector<ViewModel> views;
    std::vector<QuantizedView> quantized;  // one per view, the fixed-point product tables

    Eigen::Matrix3Xd base() const { return person_base(model, shape); }
};

// Trains every view and fills a bundle: the geometry from `wfm_text`, the tracked units `aus`, the person's
// shape, the mean of the samples' parameters, float and quantised tables per view.
struct BundleOptions {
    std::vector<double> views{0.0};
    NormalizedFaceOptions face;
    TrainOptions train;  // train.aus is set from `aus`
    std::string name, created;
};
ModelBundle train_bundle(const std::string& wfm_text, const std::string& aus, const PersonShape& shape,
                         const std::vector<TrainingSample>& samples, const BundleOptions& options);

// Writes atomically (temporary file + rename). Deterministic: the same bundle gives the same bytes.
void save_bundle(const std::filesystem::path& path, const ModelBundle& bundle);
std::vector<std::uint8_t> serialize_bundle(const ModelBundle& bundle);
// Checks magic, version, every size and the CRC; throws InputError naming the file and the problem.
ModelBundle load_bundle(const std::filesystem::path& path);
ModelBundle parse_bundle(const std::vector<std::uint8_t>& bytes, const std::string& source);

}  // namespace facecap::tracker
