// `facecap export --session DIR` on a take the real facecapd records on host-sim (issue 20, item 5): the
// blendshape CSV read back by a reader written from docs/export.md's table, the JSON with its schema, the GSA
// files, the actor's calibration beside the model, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/timecode.hpp"
#include "facecap/tracker/blendshapes.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecapd_harness.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

using test::kFacecap;

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    return f;
}

// A reader written from docs/export.md "csv-blendshapes": 66 columns, Timecode, BlendShapeCount = 61, the 52
// ARKit names capitalised in Apple's order, nine head and eye angles, Seq, State, TimecodeFlag.
struct CsvTake {
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;
    std::string error;
};

CsvTake read_blendshape_csv(const fs::path& file) {
    CsvTake t;
    std::ifstream in(file, std::ios::binary);
    std::string line;
    if (!std::getline(in, line)) return {{}, {}, "no header"};
    t.header = split(line);
    std::vector<std::string> want = {"Timecode", "BlendShapeCount"};
    for (std::string_view n : ft::arkit_blendshape_names()) {
        std::string c(n);
        c[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(c[0])));
        want.push_back(c);
    }
    for (const char* n : {"HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll",
                          "RightEyeYaw", "RightEyePitch", "RightEyeRoll", "Seq", "State", "TimecodeFlag"})
        want.emplace_back(n);
    if (t.header != want) return {{}, {}, "header differs from the documented columns: " + line};
    while (std::getline(in, line)) {
        auto f = split(line);
        if (f.size() != 66) return {{}, {}, "row with " + std::to_string(f.size()) + " fields: " + line};
        if (f[1] != "61") return {{}, {}, "BlendShapeCount " + f[1]};
        t.rows.push_back(std::move(f));
    }
    return t;
}

class Export : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() {
        set_up_suite({{"first30", 0, 30, 1}, {"every5", 0, 500, 5}, {"five", 0, 5, 1}});
    }

    // One virtual-time host-sim take of the first 30 frames; its session folder.
    fs::path record(const std::vector<std::string>& extra = {}, const std::string& frames = "first30") {
        const fs::path sessions = tmp_.file("sessions" + std::to_string(++takes_));
        std::vector<std::string> a = {"--virtual-time", "--set", "tracker.smoothing=none"};
        a.insert(a.end(), extra.begin(), extra.end());
        const auto run = test::run_command(args(sessions, subset(frames), a), 900s);
        EXPECT_EQ(run.exit_code, 0) << run.output;
        const auto dirs = test::session_dirs(sessions);
        EXPECT_EQ(dirs.size(), 1u) << run.output;
        return dirs.empty() ? fs::path() : dirs[0];
    }
    static test::CommandResult run_export(const fs::path& session, const std::vector<std::string>& extra) {
        std::vector<std::string> a = {kFacecap, "export", "--session", session.string()};
        a.insert(a.end(), extra.begin(), extra.end());
        return test::run_command(a, 300s);
    }
    int takes_ = 0;
};

// The weights the mapper gives frames.csv's units (the reference the exports are checked against).
std::vector<std::vector<float>> expected_weights(const fs::path& session, const ft::BlendCalibration& cal,
                                                 std::vector<std::string>* names = nullptr) {
    session::RowsScan scan;
    const auto rows = session::read_rows_file(session / "frames.csv", &scan);
    const ft::BlendshapeMapper mapper(scan.au_names, cal);
    if (names) *names = mapper.names();
    std::vector<std::vector<float>> w;
    for (const auto& r : rows) {
        std::vector<float> out(mapper.size());
        mapper.map(r.au, out);
        w.push_back(out);
    }
    return w;
}

TEST_F(Export, BlendshapeCsvFollowsTheDocumentedColumnsWithTimecodeOnePerFrame) {
    const fs::path s = record();
    ASSERT_FALSE(s.empty());
    const fs::path out = tmp_.file("take.csv");
    const auto r = run_export(s, {"--format", "csv-blendshapes", "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("export: 30 frames"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("timecode 25 (the camera's fps), 0 repeated, 0 skipped"), std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("blendshapes uncalibrated (no "), std::string::npos) << r.output;

    const CsvTake csv = read_blendshape_csv(out);
    ASSERT_TRUE(csv.error.empty()) << csv.error;
    ASSERT_EQ(csv.rows.size(), 30u);
    std::vector<std::string> names;
    const auto weights = expected_weights(s, {}, &names);
    const TimecodeRate rate{25, 1, false};
    std::uint32_t prev_label = 0;
    for (std::size_t i = 0; i < csv.rows.size(); ++i) {
        const auto& row = csv.rows[i];
        const auto tc = parse_timecode(row[0], rate);
        ASSERT_TRUE(tc.has_value()) << tc.error();
        const std::uint32_t label = *timecode_label(*tc, rate);
        if (i > 0) {
            EXPECT_EQ(label, prev_label + 1) << row[0];
        }
        prev_label = label;
        EXPECT_EQ(row[63], std::to_string(i)) << "Seq";
        EXPECT_EQ(row[64], "tracking");
        EXPECT_EQ(row[65], "ok");
        for (std::size_t c = 2; c < 54; ++c) {
            std::string arkit = csv.header[c];
            arkit[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(arkit[0])));
            const auto at = std::find(names.begin(), names.end(), arkit);
            const float want =
                at == names.end() ? 0.0f : weights[i][static_cast<std::size_t>(at - names.begin())];
            EXPECT_EQ(std::stof(row[c]), want) << csv.header[c] << " row " << i;
        }
    }
    // The thesis units drive jaw opening on Talking Face.
    double jaw = 0;
    for (const auto& row : csv.rows) jaw = std::max(jaw, std::stod(row[2 + 17]));  // jawOpen: ARKit index 17
    EXPECT_GT(jaw, 0.05);
}

TEST_F(Export, TheActorsCalibrationBesideTheModelIsUsedAndNamed) {
    // The take's model copied with a calibration beside it (NAME.blend).
    const fs::path model = tmp_.file("actor.fcm");
    fs::copy_file(model_, model);
    ft::BlendCalibration cal;
    cal.actor = "franck";
    cal.units.push_back({"AUV11", 0.1f, -0.2f, 0.3f});
    ft::save_blend_calibration(ft::blend_calibration_path(model), cal);
    const fs::path s = record({"--set", "model.path=" + model.string()});
    ASSERT_FALSE(s.empty());
    const fs::path out = tmp_.file("take.json");
    const auto r = run_export(s, {"--format", "json", "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("blendshapes " + ft::blend_calibration_path(model).string()), std::string::npos)
        << r.output;

    const auto doc = nlohmann::json::parse(test::slurp(out));
    EXPECT_EQ(doc["format"], "facecap-take");
    const auto& schema = doc["schema"];
    EXPECT_EQ(schema["timecode_rate"], "25");
    EXPECT_EQ(schema["model"]["name"], "actor");
    std::vector<std::string> names;
    const auto weights = expected_weights(s, cal, &names);
    EXPECT_EQ(schema["blendshape_names"].get<std::vector<std::string>>(), names);
    ASSERT_EQ(doc["frames"].size(), weights.size());
    for (std::size_t i = 0; i < weights.size(); ++i)
        EXPECT_EQ(doc["frames"][i]["blendshapes"].get<std::vector<float>>(), weights[i]) << i;
    EXPECT_EQ(doc["counts"]["timecode_repeated"], 0);
    // --uncalibrated gives other weights for jawOpen.
    const fs::path plain = tmp_.file("plain.json");
    ASSERT_EQ(run_export(s, {"--format", "json", "--out", plain.string(), "--uncalibrated"}).exit_code, 0);
    const auto doc2 = nlohmann::json::parse(test::slurp(plain));
    EXPECT_NE(doc2["frames"][0]["blendshapes"][0], doc["frames"][0]["blendshapes"][0]);
}

TEST_F(Export, GsaFilesCarryEachFramesParameters) {
    const fs::path s = record();
    ASSERT_FALSE(s.empty());
    const fs::path dir = tmp_.file("gsa");
    const auto r = run_export(s, {"--format", "gsa", "--out", dir.string()});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto rows = session::read_rows_file(s / "frames.csv");
    ASSERT_EQ(rows.size(), 30u);
    for (const auto& row : rows) {
        const ft::Gsa g = ft::read_gsa(dir / (row.stem + ".gsa"));
        // GSA holds float32: the row's values rounded to float.
        EXPECT_EQ(g.rx, static_cast<float>(row.rx)) << row.stem;
        EXPECT_EQ(g.ty, static_cast<float>(row.ty)) << row.stem;
        EXPECT_EQ(g.zx, static_cast<float>(row.scale)) << row.stem;
    }
}

TEST_F(Export, BadInputGetsAClearError) {
    const auto none = run_export(tmp_.file("nowhere"), {"--format", "json", "--out", tmp_.file("x.json")});
    EXPECT_EQ(none.exit_code, 1) << none.output;
    EXPECT_NE(none.output.find("manifest.yaml: not found"), std::string::npos) << none.output;
    const auto usage = run_export(tmp_.file("nowhere"), {"--format", "fbx", "--out", tmp_.file("x.fbx")});
    EXPECT_EQ(usage.exit_code, 2) << usage.output;

    const fs::path s = record();
    ASSERT_FALSE(s.empty());
    const fs::path bad = tmp_.file("bad.blend");
    std::ofstream(bad) << "# facecap blendshape calibration 1\nunit AUV11 neutral 1 low 2 high 3\n";
    const auto cal =
        run_export(s, {"--format", "json", "--out", tmp_.file("y.json"), "--calibration", bad.string()});
    EXPECT_EQ(cal.exit_code, 1) << cal.output;
    EXPECT_NE(cal.output.find("bad.blend:2: unit AUV11"), std::string::npos) << cal.output;
    const auto rate = run_export(s, {"--format", "json", "--out", tmp_.file("z.json"), "--rate", "23.976"});
    EXPECT_EQ(rate.exit_code, 1) << rate.output;
    EXPECT_NE(rate.output.find("'23.976'"), std::string::npos) << rate.output;
}

// blend-calibrate: a neutral take and a range-of-motion take of the same model give NAME.blend beside it,
// which export then uses.
TEST_F(Export, BlendCalibrateStoresTheActorsRangesBesideTheModelForExport) {
    const fs::path model = tmp_.file("actor2.fcm");
    fs::copy_file(model_, model);
    const std::vector<std::string> with_model = {"--set", "model.path=" + model.string()};
    const fs::path neutral = record(with_model, "first30"), rom = record(with_model, "every5");
    ASSERT_FALSE(neutral.empty());
    ASSERT_FALSE(rom.empty());
    const auto r = test::run_command(
        {kFacecap, "blend-calibrate", "--neutral", neutral.string(), "--rom", rom.string()}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const fs::path file = ft::blend_calibration_path(model);
    EXPECT_NE(r.output.find("neutral 30 tracked frames, range of motion 100 -> " + file.string()),
              std::string::npos)
        << r.output;
    const ft::BlendCalibration cal = ft::load_blend_calibration(file);
    EXPECT_EQ(cal.actor, "actor2");
    ASSERT_EQ(cal.units.size(), 6u);
    // AUV11's neutral is the median of the neutral take's AUV11 (30 values: the mean of the middle two).
    session::RowsScan scan;
    std::vector<float> jaw;
    for (const auto& row : session::read_rows_file(neutral / "frames.csv", &scan)) jaw.push_back(row.au[0]);
    ASSERT_EQ(scan.au_names[0], "AUV11");
    std::sort(jaw.begin(), jaw.end());
    EXPECT_NEAR(cal.find("AUV11")->neutral, (jaw[14] + jaw[15]) / 2, 1e-6);
    EXPECT_LT(cal.find("AUV11")->neutral, cal.find("AUV11")->high);

    const fs::path out = tmp_.file("calibrated.json");
    const auto e = run_export(rom, {"--format", "json", "--out", out.string()});
    ASSERT_EQ(e.exit_code, 0) << e.output;
    EXPECT_NE(e.output.find("blendshapes " + file.string()), std::string::npos) << e.output;
    const auto doc = nlohmann::json::parse(test::slurp(out));
    const auto weights = expected_weights(rom, cal);
    ASSERT_EQ(doc["frames"].size(), weights.size());
    for (std::size_t i = 0; i < weights.size(); ++i)
        EXPECT_EQ(doc["frames"][i]["blendshapes"].get<std::vector<float>>(), weights[i]) << i;

    // Too short a neutral take is refused, saying why.
    const fs::path short_take = record(with_model, "five");
    const auto refused = test::run_command(
        {kFacecap, "blend-calibrate", "--neutral", short_take.string(), "--rom", rom.string()}, 300s);
    EXPECT_EQ(refused.exit_code, 1) << refused.output;
    EXPECT_NE(refused.output.find("the neutral take has 5 tracked frames; at least 10 are needed"),
              std::string::npos)
        << refused.output;
}

}  // namespace
