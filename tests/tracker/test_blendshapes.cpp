// Blendshapes: the mapping table against CANDIDE-3's units, the values, the per-side units, and the
// per-actor calibration and its file.
#include "facecap/tracker/blendshapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "test_data.hpp"

namespace facecap::tracker {
namespace {

const std::vector<std::string> kThesisAus = {"AUV11", "AUV2", "AUV14", "AUV0", "AUV3", "AUV5"};

std::size_t at(const BlendshapeMapper& m, const std::string& name) {
    const auto it = std::find(m.names().begin(), m.names().end(), name);
    EXPECT_NE(it, m.names().end()) << name;
    return static_cast<std::size_t>(it - m.names().begin());
}

std::vector<float> mapped(const BlendshapeMapper& m, const std::vector<float>& aus) {
    std::vector<float> out(m.size(), -1.0f);
    m.map(aus, out);
    return out;
}

TEST(Blendshapes, EveryRuleNamesAUnitOfCandide3AndEveryNameIsUnique) {
    FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
    const CandideModel model = CandideModel::load(test::data_dir() / "candide3/candide3.wfm");
    std::set<std::string> keys, names;
    for (const auto& u : model.animation_units) keys.insert(u.key);
    for (const BlendshapeRule& r : blendshape_rules()) {
        EXPECT_TRUE(names.insert(std::string(r.name)).second) << r.name;
        if (!r.unit.empty()) {
            EXPECT_TRUE(keys.count(std::string(r.unit))) << r.name << ": " << r.unit;
        }
        if (!r.side_unit.empty()) {
            EXPECT_TRUE(keys.count(std::string(r.side_unit))) << r.name << ": " << r.side_unit;
        }
        EXPECT_TRUE(r.sign == 1 || r.sign == -1) << r.name;
        EXPECT_FALSE(r.why.empty()) << r.name;
        const auto arkit = arkit_blendshape_names();
        EXPECT_NE(std::find(arkit.begin(), arkit.end(), r.name), arkit.end())
            << r.name << " is not an ARKit name";
    }
    const auto arkit = arkit_blendshape_names();
    EXPECT_EQ(std::set<std::string_view>(arkit.begin(), arkit.end()).size(), 52u);
}

TEST(Blendshapes, TheThesisUnitsDriveFourteenShapesInPairs) {
    const BlendshapeMapper m(kThesisAus);
    const std::vector<std::string> expected = {
        "jawOpen",          "mouthSmileLeft",    "mouthSmileRight",  "mouthFrownLeft",    "mouthFrownRight",
        "mouthStretchLeft", "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight", "browDownLeft",
        "browDownRight",    "browInnerUp",       "browOuterUpLeft",  "browOuterUpRight"};
    EXPECT_EQ(m.names(), expected);
    EXPECT_EQ(m.drivers()[at(m, "mouthSmileLeft")], "AUV14-");
    EXPECT_EQ(m.drivers()[at(m, "mouthFrownLeft")], "AUV14+");

    // AUV11 0.5, AUV2 -0.2, AUV14 -0.3, AUV0 1.7, AUV3 0.25, AUV5 0.
    const std::vector<float> v = mapped(m, {0.5f, -0.2f, -0.3f, 1.7f, 0.25f, 0.0f});
    EXPECT_FLOAT_EQ(v[at(m, "jawOpen")], 0.5f);
    EXPECT_FLOAT_EQ(v[at(m, "mouthStretchLeft")], 0.0f);  // negative side of a + shape: 0
    EXPECT_FLOAT_EQ(v[at(m, "mouthSmileLeft")], 0.3f);
    EXPECT_FLOAT_EQ(v[at(m, "mouthFrownLeft")], 0.0f);
    EXPECT_FLOAT_EQ(v[at(m, "mouthUpperUpLeft")], 1.0f);  // clamped
    EXPECT_FLOAT_EQ(v[at(m, "browDownRight")], 0.25f);
    EXPECT_FLOAT_EQ(v[at(m, "browInnerUp")], 0.0f);
    // Symmetric units drive equal pairs.
    for (const char* pair :
         {"mouthSmile", "mouthFrown", "mouthStretch", "mouthUpperUp", "browDown", "browOuterUp"})
        EXPECT_EQ(v[at(m, std::string(pair) + "Left")], v[at(m, std::string(pair) + "Right")]) << pair;
    for (float x : v) {
        EXPECT_GE(x, 0.0f);
        EXPECT_LE(x, 1.0f);
    }
}

TEST(Blendshapes, PerSideUnitsDriveTheSidesApartOnlyWhenBothAreTracked) {
    const std::vector<std::string> both = {"AUV6", "FAP19_close_t_l_eyelid", "FAP20_close_t_r_eyelid"};
    const BlendshapeMapper m(both);
    EXPECT_EQ(m.drivers()[at(m, "eyeBlinkLeft")], "FAP19_close_t_l_eyelid+");
    EXPECT_EQ(m.drivers()[at(m, "eyeBlinkRight")], "FAP20_close_t_r_eyelid+");
    const std::vector<float> v = mapped(m, {0.9f, 0.8f, 0.1f});
    EXPECT_FLOAT_EQ(v[at(m, "eyeBlinkLeft")], 0.8f);
    EXPECT_FLOAT_EQ(v[at(m, "eyeBlinkRight")], 0.1f);

    const std::vector<std::string> one = {"AUV6", "FAP19_close_t_l_eyelid"};
    const BlendshapeMapper m1(one);
    EXPECT_EQ(m1.drivers()[at(m1, "eyeBlinkLeft")], "AUV6+");
    EXPECT_EQ(m1.drivers()[at(m1, "eyeBlinkRight")], "AUV6+");
}

TEST(Blendshapes, ANonFiniteUnitValueGivesZero) {
    const BlendshapeMapper m(kThesisAus);
    const std::vector<float> v = mapped(m, {std::numeric_limits<float>::quiet_NaN(), 0, 0, 0, 0, 0});
    EXPECT_EQ(v[at(m, "jawOpen")], 0.0f);
}

std::vector<std::vector<float>> rows(std::size_t n, float base, float spread, std::uint32_t seed) {
    std::vector<std::vector<float>> r;
    for (std::size_t i = 0; i < n; ++i) {
        std::vector<float> row;
        for (std::size_t u = 0; u < kThesisAus.size(); ++u) {
            seed = seed * 1664525u + 1013904223u;
            const float x = (seed >> 8) / float(1u << 24) * 2.0f - 1.0f;
            row.push_back(u == 5 ? 0.3f : base + spread * x);  // AUV5 never moves
        }
        r.push_back(row);
    }
    return r;
}

TEST(BlendCalibration, NeutralIsTheMedianAndTheRangeOfMotionItsPercentiles) {
    const auto neutral = rows(51, 0.1f, 0.01f, 1), rom = rows(500, 0.1f, 0.6f, 2);
    const auto c = calibrate_blendshapes(kThesisAus, neutral, rom);
    ASSERT_TRUE(c.has_value()) << c.error();
    const UnitRange* jaw = c->find("AUV11");
    ASSERT_NE(jaw, nullptr);
    EXPECT_NEAR(jaw->neutral, 0.1f, 0.01f);
    EXPECT_NEAR(jaw->high, 0.1f + 0.6f * 0.96f, 0.05f);
    EXPECT_NEAR(jaw->low, 0.1f - 0.6f * 0.96f, 0.05f);
    // AUV5 does not move: both sides keep the uncalibrated extent, and the notes say so.
    const UnitRange* brow = c->find("AUV5");
    ASSERT_NE(brow, nullptr);
    EXPECT_FLOAT_EQ(brow->high, brow->neutral + 1.0f);
    EXPECT_EQ(c->notes.size(), 2u);

    const BlendshapeMapper m(kThesisAus, *c);
    std::vector<float> at_neutral(kThesisAus.size()), at_high(kThesisAus.size());
    for (std::size_t u = 0; u < kThesisAus.size(); ++u) {
        at_neutral[u] = c->units[u].neutral;
        at_high[u] = c->units[u].high;
    }
    for (float x : mapped(m, at_neutral)) EXPECT_FLOAT_EQ(x, 0.0f);
    EXPECT_FLOAT_EQ(mapped(m, at_high)[at(m, "jawOpen")], 1.0f);
}

TEST(BlendCalibration, ShortTakesAndMismatchedRowsAreRefused) {
    const auto ok = rows(20, 0, 0.5f, 3);
    const auto r1 = calibrate_blendshapes(kThesisAus, rows(9, 0, 0.1f, 4), ok);
    ASSERT_FALSE(r1.has_value());
    EXPECT_NE(r1.error().find("neutral take has 9 tracked frames"), std::string::npos) << r1.error();
    auto bad = ok;
    bad[7].pop_back();
    const auto r2 = calibrate_blendshapes(kThesisAus, ok, bad);
    ASSERT_FALSE(r2.has_value());
    EXPECT_NE(r2.error().find("range-of-motion take's row 7 has 5 values"), std::string::npos) << r2.error();
}

class BlendFile : public ::testing::Test {
  protected:
    std::filesystem::path dir =
        std::filesystem::temp_directory_path() /
        ("facecap_blend_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    void SetUp() override { std::filesystem::create_directories(dir); }
    void TearDown() override { std::filesystem::remove_all(dir); }
    std::filesystem::path write(const std::string& text) {
        const auto p = dir / "actor.blend";
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }
    std::string load_error(const std::string& text) {
        try {
            load_blend_calibration(write(text));
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    }
};

TEST_F(BlendFile, SavedCalibrationLoadsEqual) {
    auto c = calibrate_blendshapes(kThesisAus, rows(30, 0.05f, 0.01f, 5), rows(200, 0.0f, 0.4f, 6));
    ASSERT_TRUE(c.has_value());
    BlendCalibration saved = *c;
    saved.actor = "franck 2026-12-20";
    save_blend_calibration(dir / "a.blend", saved);
    EXPECT_EQ(load_blend_calibration(dir / "a.blend"), saved);
}

TEST_F(BlendFile, MalformedFilesNameTheFileAndLine) {
    const std::string head = "# facecap blendshape calibration 1\n";
    EXPECT_NE(load_error("hello\n").find("actor.blend:1: not a facecap blendshape calibration"),
              std::string::npos);
    EXPECT_NE(
        load_error(head + "actor x\nunit AUV11 neutral 0 low -1\n").find("actor.blend:3: expected 'unit KEY"),
        std::string::npos);
    EXPECT_NE(
        load_error(head + "unit AUV11 neutral 0.5 low 0.6 high 1\n").find(":2: unit AUV11: needs finite"),
        std::string::npos);
    EXPECT_NE(load_error(head + "unit AUV11 neutral 0 low -1 high nan\n").find("actor.blend:2: "),
              std::string::npos);
    EXPECT_NE(load_error(head + "unit A neutral 0 low -1 high 1\nunit A neutral 0 low -1 high 1\n")
                  .find(":3: unit A is given twice"),
              std::string::npos);
    EXPECT_NE(load_error(head + "colour blue\n").find(":2: unknown entry"), std::string::npos);
    EXPECT_NE(load_error("").find("empty file"), std::string::npos);
}

// docs/blendshapes.md's table is the mapper's, row for row.
TEST(Docs, BlendshapeTableMatchesTheMapper) {
    const std::string doc = test::read_file(test::source_dir() / "docs/blendshapes.md");
    const auto begin = doc.find("<!-- blendshape-table:begin -->"),
               end = doc.find("<!-- blendshape-table:end -->");
    ASSERT_NE(begin, std::string::npos);
    ASSERT_NE(end, std::string::npos);
    std::istringstream table(doc.substr(begin, end - begin));
    std::vector<std::string> rows;
    for (std::string line; std::getline(table, line);)
        if (line.rfind("| `", 0) == 0) rows.push_back(line);
    const auto rules = blendshape_rules();
    ASSERT_EQ(rows.size(), rules.size());
    for (std::size_t i = 0; i < rules.size(); ++i) {
        const BlendshapeRule& r = rules[i];
        const std::string side = r.side_unit.empty() ? "—" : "`" + std::string(r.side_unit) + "`";
        const std::string want = "| `" + std::string(r.name) + "` | `" + std::string(r.unit) + "` | " +
                                 (r.sign > 0 ? "+" : "-") + " | " + side + " | " + std::string(r.why) + " |";
        EXPECT_EQ(rows[i], want) << "docs/blendshapes.md row " << i;
    }
}

}  // namespace
}  // namespace facecap::tracker
