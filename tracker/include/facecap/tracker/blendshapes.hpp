// Blendshapes: CANDIDE-3 animation units mapped to a documented subset of ARKit's 52 blendshape names, with
// values 0..1, and the per-actor calibration (neutral and range of motion) that scales them
// (docs/blendshapes.md has the table and the reasons).
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/expected.hpp"

namespace facecap::tracker {

// One row of the mapping table. The blendshape is driven by `unit` (a CANDIDE-3 unit key, e.g. "AUV11")
// in the direction `sign`; when both `left_unit` and `right_unit` keys are among the tracked units, a Left
// and Right pair is driven by them instead (their + direction), so the sides move apart.
struct BlendshapeRule {
    std::string_view name;       // ARKit name, e.g. "jawOpen", "browDownLeft"
    std::string_view unit;       // symmetric unit that drives it ("" when only side units can)
    int sign;                    // +1: the unit's positive direction; -1: its negative direction
    std::string_view side_unit;  // the per-side unit for this name ("" when CANDIDE-3 has none)
    std::string_view why;        // one line for the docs table
};

// The whole table, in output order (ARKit's order within each group).
std::span<const BlendshapeRule> blendshape_rules();

// ARKit's 52 blendshape names (ARFaceAnchor.BlendShapeLocation) in Apple's documented order: the columns of
// `facecap export --format csv-blendshapes`. Every rule's name is one of them.
std::span<const std::string_view> arkit_blendshape_names();

// A unit's calibrated range in model units: `neutral` maps to 0; `high` (above neutral) and `low` (below
// it) map to 1 for the + and - directions. Uncalibrated: neutral 0, low -1, high +1 (one CANDIDE-3 unit,
// the unit's full displacement as the model file defines it).
struct UnitRange {
    std::string unit;
    float neutral = 0.0f;
    float low = -1.0f;
    float high = 1.0f;
    bool operator==(const UnitRange&) const = default;
};

struct BlendCalibration {
    std::string actor;               // free text, e.g. the model name it was made for
    std::vector<UnitRange> units;    // units not listed use the uncalibrated range
    std::vector<std::string> notes;  // what calibrate_blendshapes could not measure and defaulted

    const UnitRange* find(std::string_view unit) const;
    bool operator==(const BlendCalibration& o) const { return actor == o.actor && units == o.units; }
};

// Per-actor calibration from two takes' tracked rows (each row: the AU values in `au_names` order):
// `neutral` is a relaxed face (its median per unit is neutral) and `rom` a range-of-motion take (its 2nd
// and 98th percentiles are low and high). A unit whose range of motion spans less than 0.05 on a side
// keeps the uncalibrated extent on that side, noted. Refused when either take has fewer than 10 rows or a
// row does not match au_names.
Expected<BlendCalibration> calibrate_blendshapes(std::span<const std::string> au_names,
                                                 std::span<const std::vector<float>> neutral,
                                                 std::span<const std::vector<float>> rom);

// The calibration file beside a model ("NAME.blend", text, docs/blendshapes.md). save throws on a write
// error; load throws InputError naming the file and line of a malformed entry.
// Where a model's calibration lives: beside it, NAME.fcm -> NAME.blend.
std::filesystem::path blend_calibration_path(const std::filesystem::path& model);
void save_blend_calibration(const std::filesystem::path& path, const BlendCalibration& calibration);
BlendCalibration load_blend_calibration(const std::filesystem::path& path);
// The same from the file's text; `source` names it in errors.
BlendCalibration parse_blend_calibration(std::string_view text, const std::string& source);

// Maps one frame's AU values (in the order of the au_names given at construction) to the blendshapes the
// tracked units can drive. map() does not allocate.
class BlendshapeMapper {
  public:
    explicit BlendshapeMapper(std::span<const std::string> au_names,
                              const BlendCalibration& calibration = {});

    // The blendshapes this unit set drives, in blendshape_rules() order.
    const std::vector<std::string>& names() const { return names_; }
    // For each name, the unit key that drives it and the direction ("AUV14-" for AUV14's negative side).
    const std::vector<std::string>& drivers() const { return drivers_; }
    std::size_t size() const { return names_.size(); }

    // out.size() must be size(); au_values.size() the number of au_names.
    void map(std::span<const float> au_values, std::span<float> out) const;

  private:
    struct Term {
        std::size_t unit;  // index into the AU values
        float neutral;
        float extent;  // signed: (value - neutral) / extent, clamped to 0..1
    };
    std::vector<std::string> names_, drivers_;
    std::vector<Term> terms_;
};

}  // namespace facecap::tracker
