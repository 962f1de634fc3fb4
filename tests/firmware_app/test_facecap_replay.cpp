// `facecap replay --session DIR` on sessions the real facecapd records on host-sim (issue 21, item 1): a take
// replayed bit for bit, a changed byte of frames.csv named by its field, a missing row, a real-time take whose
// frames were dropped in the queue, and a take recorded without frames.
#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "facecapd_harness.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

using test::kFacecap;

std::vector<std::string> lines_of(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
}

void write_lines(const fs::path& file, const std::vector<std::string>& lines) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    for (const auto& l : lines) out << l << '\n';
}

std::vector<std::string> fields(const std::string& line) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    return f;
}

// The line of frames.csv whose seq is `seq` (the header is line 0).
std::size_t row_line(const std::vector<std::string>& lines, const std::string& seq) {
    for (std::size_t i = 1; i < lines.size(); ++i)
        if (lines[i].rfind(seq + ",", 0) == 0) return i;
    ADD_FAILURE() << "no row with seq " << seq;
    return 0;
}

class Replay : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() { set_up_suite({{"first50", 0, 50, 1}, {"first10", 0, 10, 1}}); }

    // One host-sim take of `frames` with `extra` arguments; its session folder.
    fs::path record(const fs::path& frames, const std::vector<std::string>& extra) {
        const fs::path sessions = tmp_.file("sessions" + std::to_string(++takes_));
        const auto run = test::run_command(args(sessions, frames, extra), 900s);
        EXPECT_EQ(run.exit_code, 0) << run.output;
        const auto dirs = test::session_dirs(sessions);
        EXPECT_EQ(dirs.size(), 1u) << run.output;
        return dirs.empty() ? fs::path() : dirs[0];
    }
    static test::CommandResult replay(const fs::path& session, const std::vector<std::string>& extra = {}) {
        std::vector<std::string> a = {kFacecap, "replay", "--session", session.string()};
        a.insert(a.end(), extra.begin(), extra.end());
        return test::run_command(a, 900s);
    }
    // A lossless take replays identically, and a changed digit of frame 20's rx is named as the first difference.
    void replay_is_identical_then_names_a_changed_byte(const fs::path& session, int frames) {
        ASSERT_FALSE(session.empty());
        const auto same = replay(session);
        EXPECT_EQ(same.exit_code, 0) << same.output;
        const std::string n = std::to_string(frames);
        EXPECT_NE(same.output.find("identical: " + n + "/" + n + " frames compared"), std::string::npos) << same.output;
        EXPECT_NE(same.output.find("dropped on the unit: 0 rows"), std::string::npos) << same.output;
        EXPECT_EQ(same.output.find("first difference"), std::string::npos) << same.output;

        const fs::path csv = session / "frames.csv";
        std::vector<std::string> lines = lines_of(csv);
        const std::size_t i = row_line(lines, "20");
        ASSERT_GT(i, 0u);
        const std::vector<std::string> f = fields(lines[i]);
        ASSERT_GT(f.size(), 6u);
        const std::string rx = f[6];  // seq,stem,state,view,mono_ns,real_ns,rx
        const std::size_t at = lines[i].find("," + rx + ",") + rx.size();  // the last digit of rx
        ASSERT_TRUE(std::isdigit(static_cast<unsigned char>(lines[i][at]))) << lines[i];
        lines[i][at] = lines[i][at] == '9' ? '0' : static_cast<char>(lines[i][at] + 1);
        write_lines(csv, lines);
        const auto changed = replay(session);
        EXPECT_EQ(changed.exit_code, 1) << changed.output;
        EXPECT_NE(changed.output.find("identical: " + std::to_string(frames - 1) + "/" + n), std::string::npos)
            << changed.output;
        EXPECT_NE(changed.output.find("first difference: seq 20 (franck_00020): rx differs: session "),
                  std::string::npos)
            << changed.output;
    }

    int takes_ = 0;
};

}  // namespace

TEST_F(Replay, ManifestRecordsTheResolvedBoardTrackerAndCalibration) {
    const fs::path s = record(subset("first10"), {"--virtual-time", "--set", "record.frames=y4m", "--init", "mean"});
    const std::string m = test::slurp(s / "manifest.yaml");
    // Keys host-sim.yaml does not set come with their defaults; --set and --init are applied.
    for (const char* line : {"board_config:\n", "  tracker.max_iterations: \"20\"\n", "  sessions.min_free_mib: \"64\"\n",
                             "  record.frames: \"y4m\"\n", "  calibration.convention: \"bouguet\"\n", "tracker:\n",
                             "  kind: \"fixed\"\n", "  init: \"mean\"\n", "  lost_factor: \"30\"\n",
                             "calibration:\n  enabled: \"false\"\n", "recording:\n  frames_file: \"frames.y4m\"\n",
                             "  index_file: \"frames_index.csv\"\n", "  frames: 10\n"})
        EXPECT_NE(m.find(line), std::string::npos) << line << " not in\n" << m;
    EXPECT_EQ(lines_of(s / "frames_index.csv").size(), 11u);
    const auto r = replay(s);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("init mean"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("identical: 10/10 frames compared"), std::string::npos) << r.output;
}

TEST_F(Replay, A50FrameTakeIsIdenticalAndAChangedByteIsNamed) {
    const fs::path s = record(subset("first50"), {"--virtual-time", "--set", "record.frames=y4m"});
    replay_is_identical_then_names_a_changed_byte(s, 50);
}

TEST_F(Replay, ARecordedFrameWithoutItsRowIsTrackedAndReported) {
    const fs::path s = record(subset("first10"), {"--virtual-time", "--set", "record.frames=y4m"});
    std::vector<std::string> lines = lines_of(s / "frames.csv");
    lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(row_line(lines, "4")));
    write_lines(s / "frames.csv", lines);
    const auto r = replay(s, {"--out", tmp_.file("report.csv")});
    EXPECT_EQ(r.exit_code, 0) << r.output;  // every frame that has a row still matches: the tracker saw frame 4
    EXPECT_NE(r.output.find("identical: 9/9 frames compared"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("no row: 1 recorded frames without a row"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("seq 4: in the recording, no row in frames.csv"), std::string::npos) << r.output;
    const auto report = lines_of(tmp_.file("report.csv"));
    ASSERT_EQ(report.size(), 11u);
    EXPECT_EQ(report[5], "4,,no_row,,,");
    EXPECT_EQ(report[6], "5,franck_00005,identical,,,");
}

// Real time at 250 fps with one queue slot: the tracker cannot keep up, frames are dropped in the queue (rows
// with state 3, no image). The replay skips exactly those and matches every frame the unit tracked.
TEST_F(Replay, FramesDroppedOnTheUnitAreSkippedAndTheRestIsIdentical) {
    const fs::path s = record(subset("first50"), {"--set", "record.frames=y4m", "--set", "camera.fps=250",
                                                  "--frame-queue", "1"});
    const auto rows = test::read_csv(s / "frames.csv");
    std::size_t dropped = 0, tracked = 0;
    for (const auto& row : rows) (row.at("state") == "3" ? dropped : tracked)++;
    ASSERT_GT(dropped, 0u) << "no frame was dropped: the test needs a take with drops";
    ASSERT_GT(tracked, 0u);
    const auto r = replay(s, {"--out", tmp_.file("report.csv")});
    EXPECT_NE(r.output.find("dropped on the unit: " + std::to_string(dropped) + " rows"), std::string::npos)
        << r.output;
    // In real time the recorder may also fall behind and skip an image (a row stays): from then on the unit's
    // tracker saw a frame the replay cannot, so only the frames before the first such row must be identical.
    const auto report = lines_of(tmp_.file("report.csv"));
    ASSERT_EQ(report.size(), rows.size() + 1) << r.output;
    bool skipped = false;
    std::size_t identical = 0;
    for (std::size_t i = 1; i < report.size(); ++i) {
        const std::string result = fields(report[i]).at(2);
        skipped = skipped || result == "not_recorded";
        if (!skipped) {
            EXPECT_TRUE(result == "identical" || result == "dropped") << report[i] << "\n" << r.output;
        }
        identical += result == "identical";
    }
    if (!skipped) {
        EXPECT_EQ(r.exit_code, 0) << r.output;
        EXPECT_EQ(identical, tracked) << r.output;
    }
}

TEST_F(Replay, ASessionWithoutFramesIsRefusedNamingRecordFrames) {
    const fs::path s = record(subset("first10"), {"--virtual-time"});
    const auto r = replay(s);
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("record.frames: none"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("record.frames=y4m"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find((s / "manifest.yaml").string()), std::string::npos) << r.output;
}

TEST_F(Replay, ReplayOf500FramesIsIdenticalAndAChangedByteIsNamed) {
    const fs::path s = record(test::data_dir() / "talking_face/images",
                              {"--virtual-time", "--set", "record.frames=y4m"});  // frames 0-499, all there are
    replay_is_identical_then_names_a_changed_byte(s, 500);
}
