// Blendshapes from CANDIDE-3 units: the mapping table, the per-actor calibration and its file.
#include "facecap/tracker/blendshapes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "facecap/tracker/error.hpp"

namespace facecap::tracker {
namespace {

// ARKit names; CANDIDE-3 unit keys as the model file's comments give them (tracker/candide_model.cpp).
// MPEG-4's "l" units are the face's own left, as ARKit's "Left" is.
constexpr std::array kRules = {
    BlendshapeRule{"jawOpen", "AUV11", +1, "", "AUV11 is jaw drop (AU26/27)"},
    BlendshapeRule{"jawForward", "FAP14_thrust_jaw", +1, "", "MPEG-4 FAP 14 thrusts the jaw forward"},
    BlendshapeRule{"jawLeft", "FAP15_shift_jaw", -1, "",
                   "FAP 15's negative direction: the jaw to the face's left"},
    BlendshapeRule{"jawRight", "FAP15_shift_jaw", +1, "",
                   "FAP 15 (+) moves the chin towards -x, the side away from the 'l' eyelid vertices"},
    BlendshapeRule{"mouthSmileLeft", "AUV14", -1, "FAP12_raise_l_cornerlip",
                   "AUV14's negative side raises both lip corners; FAP 12 raises the left one alone"},
    BlendshapeRule{"mouthSmileRight", "AUV14", -1, "FAP13_raise_r_cornerlip", "as mouthSmileLeft; FAP 13"},
    BlendshapeRule{"mouthFrownLeft", "AUV14", +1, "", "AUV14 is lip corner depressor (AU13/15)"},
    BlendshapeRule{"mouthFrownRight", "AUV14", +1, "", "AUV14 (symmetric)"},
    BlendshapeRule{"mouthStretchLeft", "AUV2", +1, "FAP6_stretch_l_cornerlip",
                   "AUV2 is lip stretcher (AU20); FAP 6 stretches the left corner alone"},
    BlendshapeRule{"mouthStretchRight", "AUV2", +1, "FAP7_stretch_r_cornerlip", "as mouthStretchLeft; FAP 7"},
    BlendshapeRule{"mouthPressLeft", "AUV9", +1, "", "AUV9 is lip presser (AU23/24)"},
    BlendshapeRule{"mouthPressRight", "AUV9", +1, "", "AUV9 (symmetric)"},
    BlendshapeRule{"mouthUpperUpLeft", "AUV0", +1, "", "AUV0 is upper lip raiser (AU10)"},
    BlendshapeRule{"mouthUpperUpRight", "AUV0", +1, "", "AUV0 (symmetric)"},
    BlendshapeRule{"browDownLeft", "AUV3", +1, "", "AUV3 is brow lowerer (AU4)"},
    BlendshapeRule{"browDownRight", "AUV3", +1, "", "AUV3 (symmetric)"},
    BlendshapeRule{
        "browInnerUp", "AUV3", -1, "",
        "AUV3's negative side lifts the brows from their inner ends; ARKit has one inner-brow shape"},
    BlendshapeRule{"browOuterUpLeft", "AUV5", +1, "FAP35_raise_l_o_eyebrow",
                   "AUV5 is outer brow raiser (AU2); FAP 35 raises the left outer brow alone"},
    BlendshapeRule{"browOuterUpRight", "AUV5", +1, "FAP36_raise_r_o_eyebrow", "as browOuterUpLeft; FAP 36"},
    BlendshapeRule{"eyeBlinkLeft", "AUV6", +1, "FAP19_close_t_l_eyelid",
                   "AUV6 is eyes closed (AU42-45); FAP 19 closes the left upper lid alone"},
    BlendshapeRule{"eyeBlinkRight", "AUV6", +1, "FAP20_close_t_r_eyelid", "as eyeBlinkLeft; FAP 20"},
    BlendshapeRule{"eyeSquintLeft", "AUV7", +1, "", "AUV7 is lid tightener (AU7)"},
    BlendshapeRule{"eyeSquintRight", "AUV7", +1, "", "AUV7 (symmetric)"},
    BlendshapeRule{"eyeWideLeft", "AUV10", +1, "", "AUV10 is upper lid raiser (AU5)"},
    BlendshapeRule{"eyeWideRight", "AUV10", +1, "", "AUV10 (symmetric)"},
    BlendshapeRule{"noseSneerLeft", "AUV8", +1, "", "AUV8 is nose wrinkler (AU9)"},
    BlendshapeRule{"noseSneerRight", "AUV8", +1, "", "AUV8 (symmetric)"},
    BlendshapeRule{"cheekPuff", "FAP39_puff_l_cheek", +1, "",
                   "FAP 39 puffs the cheek (CANDIDE-3 moves both)"},
};

constexpr std::array<std::string_view, 52> kArkit = {
    "eyeBlinkLeft",      "eyeLookDownLeft",    "eyeLookInLeft",
    "eyeLookOutLeft",    "eyeLookUpLeft",      "eyeSquintLeft",
    "eyeWideLeft",       "eyeBlinkRight",      "eyeLookDownRight",
    "eyeLookInRight",    "eyeLookOutRight",    "eyeLookUpRight",
    "eyeSquintRight",    "eyeWideRight",       "jawForward",
    "jawLeft",           "jawRight",           "jawOpen",
    "mouthClose",        "mouthFunnel",        "mouthPucker",
    "mouthLeft",         "mouthRight",         "mouthSmileLeft",
    "mouthSmileRight",   "mouthFrownLeft",     "mouthFrownRight",
    "mouthDimpleLeft",   "mouthDimpleRight",   "mouthStretchLeft",
    "mouthStretchRight", "mouthRollLower",     "mouthRollUpper",
    "mouthShrugLower",   "mouthShrugUpper",    "mouthPressLeft",
    "mouthPressRight",   "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft",  "mouthUpperUpRight",  "browDownLeft",
    "browDownRight",     "browInnerUp",        "browOuterUpLeft",
    "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",
    "cheekSquintRight",  "noseSneerLeft",      "noseSneerRight",
    "tongueOut"};

constexpr float kMinSpan = 0.05f;
constexpr std::size_t kMinRows = 10;
constexpr std::string_view kMagic = "# facecap blendshape calibration 1";

std::ptrdiff_t index_of(std::span<const std::string> names, std::string_view key) {
    if (key.empty()) return -1;
    const auto it = std::find(names.begin(), names.end(), key);
    return it == names.end() ? -1 : it - names.begin();
}

// The side units drive a pair only when both of the pair's side units are tracked.
bool pair_has_sides(std::span<const std::string> au_names, const BlendshapeRule& rule) {
    if (rule.side_unit.empty()) return false;
    for (const BlendshapeRule& other : kRules) {
        if (other.unit == rule.unit && other.sign == rule.sign && !other.side_unit.empty() &&
            index_of(au_names, other.side_unit) < 0)
            return false;
    }
    return true;
}

float percentile(std::vector<float> v, double p) {
    std::sort(v.begin(), v.end());
    const double at = p * static_cast<double>(v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(at);
    const double f = at - static_cast<double>(i);
    return i + 1 < v.size() ? static_cast<float>(v[i] * (1 - f) + v[i + 1] * f) : v[i];
}

Status check_rows(std::span<const std::vector<float>> rows, std::size_t units, const char* take) {
    if (rows.size() < kMinRows)
        return Unexpected{std::string("the ") + take + " take has " + std::to_string(rows.size()) +
                          " tracked frames; at least " + std::to_string(kMinRows) + " are needed"};
    for (std::size_t r = 0; r < rows.size(); ++r)
        if (rows[r].size() != units)
            return Unexpected{std::string("the ") + take + " take's row " + std::to_string(r) + " has " +
                              std::to_string(rows[r].size()) + " values for " + std::to_string(units) +
                              " units"};
    return {};
}

std::vector<float> column(std::span<const std::vector<float>> rows, std::size_t u) {
    std::vector<float> v;
    v.reserve(rows.size());
    for (const auto& row : rows) v.push_back(row[u]);
    return v;
}

}  // namespace

std::span<const BlendshapeRule> blendshape_rules() {
    return kRules;
}
std::span<const std::string_view> arkit_blendshape_names() {
    return kArkit;
}

const UnitRange* BlendCalibration::find(std::string_view unit) const {
    for (const UnitRange& r : units)
        if (r.unit == unit) return &r;
    return nullptr;
}

Expected<BlendCalibration> calibrate_blendshapes(std::span<const std::string> au_names,
                                                 std::span<const std::vector<float>> neutral,
                                                 std::span<const std::vector<float>> rom) {
    if (Status s = check_rows(neutral, au_names.size(), "neutral"); !s) return Unexpected{s.error()};
    if (Status s = check_rows(rom, au_names.size(), "range-of-motion"); !s) return Unexpected{s.error()};
    BlendCalibration c;
    for (std::size_t u = 0; u < au_names.size(); ++u) {
        UnitRange r{au_names[u]};
        r.neutral = percentile(column(neutral, u), 0.5);
        const std::vector<float> motion = column(rom, u);
        const float low = percentile(motion, 0.02), high = percentile(motion, 0.98);
        r.high = high - r.neutral >= kMinSpan ? high : r.neutral + 1.0f;
        r.low = r.neutral - low >= kMinSpan ? low : r.neutral - 1.0f;
        if (high - r.neutral < kMinSpan)
            c.notes.push_back(au_names[u] + ": no motion above neutral, kept +1");
        if (r.neutral - low < kMinSpan) c.notes.push_back(au_names[u] + ": no motion below neutral, kept -1");
        c.units.push_back(r);
    }
    return c;
}

std::filesystem::path blend_calibration_path(const std::filesystem::path& model) {
    std::filesystem::path p = model;
    return p.replace_extension(".blend");
}

void save_blend_calibration(const std::filesystem::path& path, const BlendCalibration& c) {
    std::ostringstream s;
    s << kMagic << "\nactor " << c.actor << "\n";
    s.precision(9);
    for (const UnitRange& r : c.units)
        s << "unit " << r.unit << " neutral " << r.neutral << " low " << r.low << " high " << r.high << "\n";
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << s.str();
    f.flush();
    if (!f) throw std::runtime_error(path.string() + ": cannot write the blendshape calibration");
}

namespace {

UnitRange parse_unit_line(const std::string& file, int line_no, const std::string& line) {
    std::istringstream in(line);
    std::string word, unit, k1, k2, k3;
    UnitRange r;
    if (!(in >> word >> unit >> k1 >> r.neutral >> k2 >> r.low >> k3 >> r.high) || k1 != "neutral" ||
        k2 != "low" || k3 != "high" || (in >> word))
        throw InputError(file, line_no, "expected 'unit KEY neutral N low L high H'");
    if (!std::isfinite(r.neutral) || !std::isfinite(r.low) || !std::isfinite(r.high) ||
        !(r.low < r.neutral) || !(r.neutral < r.high))
        throw InputError(file, line_no, "unit " + unit + ": needs finite low < neutral < high");
    r.unit = unit;
    return r;
}

}  // namespace

BlendCalibration load_blend_calibration(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path.string(), 0, "cannot open the blendshape calibration");
    std::ostringstream text;
    text << f.rdbuf();
    if (f.bad()) throw InputError(path.string(), 0, "read error");
    return parse_blend_calibration(text.str(), path.string());
}

BlendCalibration parse_blend_calibration(std::string_view text, const std::string& file) {
    BlendCalibration c;
    std::istringstream in{std::string(text)};
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line_no == 1) {
            if (line != kMagic)
                throw InputError(file, 1, "not a facecap blendshape calibration (first line)");
            continue;
        }
        if (line.empty()) continue;
        if (line.rfind("actor ", 0) == 0 || line == "actor") {
            c.actor = line.size() > 6 ? line.substr(6) : "";
        } else if (line.rfind("unit ", 0) == 0) {
            UnitRange r = parse_unit_line(file, line_no, line);
            if (c.find(r.unit)) throw InputError(file, line_no, "unit " + r.unit + " is given twice");
            c.units.push_back(std::move(r));
        } else {
            throw InputError(file, line_no, "unknown entry (expected 'actor' or 'unit')");
        }
    }
    if (line_no == 0) throw InputError(file, 0, "empty file");
    return c;
}

BlendshapeMapper::BlendshapeMapper(std::span<const std::string> au_names,
                                   const BlendCalibration& calibration) {
    for (const BlendshapeRule& rule : kRules) {
        const bool sides = pair_has_sides(au_names, rule);
        const std::string_view key = sides ? rule.side_unit : rule.unit;
        const int sign = sides ? +1 : rule.sign;
        const std::ptrdiff_t u = index_of(au_names, key);
        if (u < 0) continue;
        const UnitRange* cal = calibration.find(key);
        const UnitRange range = cal ? *cal : UnitRange{std::string(key)};
        const float extent = sign > 0 ? range.high - range.neutral : range.low - range.neutral;
        names_.emplace_back(rule.name);
        drivers_.push_back(std::string(key) + (sign > 0 ? "+" : "-"));
        terms_.push_back({static_cast<std::size_t>(u), range.neutral, extent});
    }
}

void BlendshapeMapper::map(std::span<const float> au_values, std::span<float> out) const {
    for (std::size_t i = 0; i < terms_.size() && i < out.size(); ++i) {
        const Term& t = terms_[i];
        const float v = t.unit < au_values.size() ? (au_values[t.unit] - t.neutral) / t.extent : 0.0f;
        out[i] = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
    }
}

}  // namespace facecap::tracker
