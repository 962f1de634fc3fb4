// facecapd's controller: button and Modbus events -> session markers, metadata, disk checks, faults (virtual
// time).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "facecap/tracker/model_name.hpp"
#include "child_process.hpp"
#include "controller.hpp"
#include "daemon.hpp"
#include "facecap/hal/clock.hpp"
#include "model_store.hpp"
#include "test_data.hpp"

using namespace facecap;
using namespace facecap::daemon;
using session::SessionState;
namespace fs = std::filesystem;

namespace {

struct Fixture {
    test::TempDir dir;
    hal::VirtualClock clock{5'000'000'000, 1'717'236'000'000'000'000LL - 5'000'000'000};
    std::uint64_t free_bytes = 1ull << 40;
    std::vector<std::string> log;
    Controller controller{options()};

    ControllerOptions options() {
        ControllerOptions o;
        o.sessions_root = std::filesystem::path(dir.path()) / "sessions";
        o.unit = "hmc01";
        o.min_free_bytes = 1000;
        o.clock = &clock;
        o.log = [this](const std::string& l) { log.push_back(l); };
        o.free_bytes = [this](const std::filesystem::path&) { return free_bytes; };
        return o;
    }
};

}  // namespace

TEST(FacecapdController, ButtonTogglesTakesInStreamOrder) {
    Fixture f;
    EXPECT_EQ(f.controller.state(), SessionState::Idle);
    EXPECT_EQ(f.controller.led(), session::LedPattern::Heartbeat);
    f.controller.button("gpio");
    EXPECT_EQ(f.controller.state(), SessionState::Tracking);
    EXPECT_TRUE(f.controller.session_open());
    auto p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].kind, PendingAction::Kind::Begin);
    EXPECT_EQ(p[0].begin.number, 1u);
    EXPECT_EQ(p[0].begin.expected_id, "20240601-100000-hmc01-0001");
    EXPECT_EQ(p[0].begin.start_mono_ns, 5'000'000'000);
    EXPECT_EQ(p[0].begin.start_real_ns, 1'717'236'000'000'000'000LL);
    EXPECT_TRUE(f.controller.take_pending().empty());  // taken once

    f.clock.advance(2'000'000'000);
    f.controller.button("gpio");
    EXPECT_EQ(f.controller.state(), SessionState::Stopping);
    f.controller.button("gpio");  // a bounce or double press while stopping: ignored, not queued
    p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].kind, PendingAction::Kind::End);
    EXPECT_NE(p[0].reason.find("gpio"), std::string::npos);
    EXPECT_TRUE(f.controller.session_open());
    f.controller.stop_complete("20240601-100000-hmc01-0001");
    EXPECT_EQ(f.controller.state(), SessionState::Idle);
    EXPECT_FALSE(f.controller.session_open());
}

TEST(FacecapdController, StartAndStopInOneBatchKeepTheirOrder) {
    Fixture f;
    EXPECT_TRUE(f.controller.control_start("modbus"));
    EXPECT_FALSE(f.controller.control_start("modbus"));  // already tracking: refused (exception 04)
    EXPECT_TRUE(f.controller.control_stop("modbus"));
    auto p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p[0].kind, PendingAction::Kind::Begin);
    EXPECT_EQ(p[1].kind, PendingAction::Kind::End);
    EXPECT_FALSE(f.controller.control_stop("modbus"));  // stopping: nothing to stop
}

TEST(FacecapdController, SessionNumbersFollowTheSessionsFolder) {
    Fixture f;
    std::filesystem::create_directories(std::filesystem::path(f.dir.path()) / "sessions" /
                                        "20240101-000000-other-0007");
    f.controller.button("gpio");
    auto p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].begin.number, 8u);
    EXPECT_EQ(f.controller.session_number(), 8u);
}

TEST(FacecapdController, MetadataAppliesToTheNextTake) {
    Fixture f;
    f.controller.set_take({"kitchen", "7", "Ana"}, "socket");
    f.controller.button("gpio");
    auto p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].begin.take, (session::TakeMetadata{"kitchen", "7", "Ana"}));
    f.controller.set_take({"kitchen", "8", "Ana"}, "modbus");  // during the take: for the next one
    EXPECT_NE(f.controller.status_line().find("take=\"7\""), std::string::npos);
    f.controller.button("gpio");
    f.controller.stop_complete("x");
    f.controller.button("gpio");
    p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 2u);  // the first take's end, the second's begin
    EXPECT_EQ(p[0].kind, PendingAction::Kind::End);
    EXPECT_EQ(p[1].begin.take.take, "8");
}

TEST(FacecapdController, FullDiskTurnsAStartIntoTheErrorState) {
    Fixture f;
    f.free_bytes = 999;  // below min_free_bytes
    EXPECT_FALSE(f.controller.control_start("modbus"));
    EXPECT_EQ(f.controller.state(), SessionState::Error);
    EXPECT_EQ(f.controller.led(), session::LedPattern::ErrorFlash);
    EXPECT_TRUE(f.controller.take_pending().empty());
    EXPECT_NE(f.controller.last_error().find("disk full"), std::string::npos);
    bool logged_free = false;
    for (const auto& l : f.log)
        logged_free = logged_free || l.find("free disk space before the take: 999") == 0;
    EXPECT_TRUE(logged_free);
    // Presses do nothing in Error; a Modbus stop acknowledges it.
    f.controller.button("gpio");
    EXPECT_EQ(f.controller.state(), SessionState::Error);
    EXPECT_TRUE(f.controller.control_stop("modbus"));
    EXPECT_EQ(f.controller.state(), SessionState::Idle);
    f.free_bytes = 5000;
    f.controller.button("gpio");
    EXPECT_EQ(f.controller.state(), SessionState::Tracking);
}

// A unit without a model: tracking takes are refused with the reason in the log, the state stays Idle (no
// error to clear), training takes still start; once a model is there the same press starts a take.
TEST(FacecapdController, NoModelRefusesTrackingTakesButNotTrainingTakes) {
    test::TempDir dir;
    hal::VirtualClock clock{5'000'000'000, 1'717'236'000'000'000'000LL};
    std::vector<std::string> log;
    std::string problem = "no model: copy <actor>.fcm into /models and select it";
    ControllerOptions o;
    o.sessions_root = fs::path(dir.path()) / "sessions";
    o.clock = &clock;
    o.log = [&log](const std::string& l) { log.push_back(l); };
    o.free_bytes = [](const fs::path&) { return std::uint64_t{1} << 40; };
    o.tracking_problem = [&problem] { return problem; };
    Controller c(o);
    EXPECT_TRUE(c.button("gpio").ignored);
    EXPECT_FALSE(c.control_start("modbus"));  // Modbus exception 04
    EXPECT_EQ(c.state(), SessionState::Idle);
    EXPECT_EQ(c.led(), session::LedPattern::Heartbeat);
    EXPECT_TRUE(c.take_pending().empty());
    ASSERT_GE(log.size(), 2u);
    EXPECT_EQ(log[log.size() - 2], "button_press from gpio refused: " + problem);
    EXPECT_EQ(log.back(), "control_start from modbus refused: " + problem);
    EXPECT_NE(c.status_line().find("state=idle"), std::string::npos) << c.status_line();
    EXPECT_EQ(c.status_line().substr(c.status_line().size() - 11), " model=none") << c.status_line();

    EXPECT_TRUE(c.control_start_training("socket"));  // enrolment needs no model
    EXPECT_TRUE(c.control_stop("socket"));
    c.take_pending();
    c.stop_complete("");
    EXPECT_EQ(c.state(), SessionState::Idle);

    problem.clear();  // a model was selected
    EXPECT_TRUE(c.button("gpio").start_session);
    EXPECT_EQ(c.state(), SessionState::Tracking);
    EXPECT_EQ(c.status_line().find("model=none"), std::string::npos);
}

TEST(FacecapdController, FaultWhileTrackingStopsTheTake) {
    Fixture f;
    f.controller.button("gpio");
    f.controller.take_pending();
    f.controller.fault("recording failed: frames.csv: No space left on device");
    EXPECT_EQ(f.controller.state(), SessionState::Error);
    auto p = f.controller.take_pending();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].kind, PendingAction::Kind::End);
    EXPECT_NE(p[0].reason.find("No space left"), std::string::npos);
    EXPECT_TRUE(f.controller.session_open());
    f.controller.stop_complete("s");
    EXPECT_EQ(f.controller.state(), SessionState::Error);
    EXPECT_FALSE(f.controller.session_open());
    EXPECT_TRUE(f.controller.clear_error("socket"));
    EXPECT_EQ(f.controller.state(), SessionState::Idle);
}

TEST(FacecapdController, WaitChangeWakesOnEvents) {
    Fixture f;
    const std::uint64_t seen = f.controller.changes();
    f.controller.button("gpio");
    const auto t0 = std::chrono::steady_clock::now();
    f.controller.wait_change(seen, std::chrono::seconds(5));
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
}

TEST(FacecapdController, TakeCommandArguments) {
    const session::TakeMetadata cur{"a", "1", "Bo"};
    EXPECT_EQ(parse_take_arguments("scene=kitchen take=7 actor=Ana", cur),
              (session::TakeMetadata{"kitchen", "7", "Ana"}));
    EXPECT_EQ(parse_take_arguments("  take=2 ", cur), (session::TakeMetadata{"a", "2", "Bo"}));
    EXPECT_EQ(parse_take_arguments("scene=\"night, \\\"rain\\\"\" actor=", cur),
              (session::TakeMetadata{"night, \"rain\"", "1", ""}));
    EXPECT_EQ(parse_take_arguments("", cur), cur);
    EXPECT_THROW(parse_take_arguments("mood=happy", cur), std::invalid_argument);
    EXPECT_THROW(parse_take_arguments("scene", cur), std::invalid_argument);
    EXPECT_THROW(parse_take_arguments("scene=\"open", cur), std::invalid_argument);
    EXPECT_THROW(parse_take_arguments("actor=" + std::string(33, 'x'), cur), std::invalid_argument);
}

TEST(FacecapdController, LedStatesForPatterns) {
    EXPECT_EQ(led_state_for(session::LedPattern::Heartbeat), hal::LedState::idle);
    EXPECT_EQ(led_state_for(session::LedPattern::Solid), hal::LedState::tracking);
    EXPECT_EQ(led_state_for(session::LedPattern::FastBlink), hal::LedState::tracking);
    EXPECT_EQ(led_state_for(session::LedPattern::ErrorFlash), hal::LedState::error);
}

TEST(FacecapdConfig, UnitNames) {
    EXPECT_EQ(session_unit_name("host-sim"), "host_sim");
    EXPECT_EQ(session_unit_name(""), "unit");
    EXPECT_EQ(session_unit_name(std::string(40, 'a')).size(), 32u);
    EXPECT_EQ(numeric_unit_id("rpi4-3"), 3);
    EXPECT_EQ(numeric_unit_id("host-sim"), 0);
    EXPECT_EQ(numeric_unit_id("cam99999999"), 65535);
}

TEST(FacecapdModels, NamesWithPathCharactersAreRefused) {
    for (const char* ok : {"ana", "Ana_2", "franck-v1.2", "x", "7th"})
        EXPECT_TRUE(tracker::check_model_name(ok).ok()) << ok << ": " << tracker::check_model_name(ok).error();
    EXPECT_TRUE(tracker::check_model_name(std::string(tracker::kMaxModelName, 'a')).ok());
    const std::pair<std::string, std::string> bad[] = {
        {"", "empty"},
        {"../x", "starts with '.'"},
        {"a/b", "character '/'"},
        {".hidden", "starts with '.'"},
        {"-rf", "starts with '-'"},
        {"_x", "starts with '_'"},
        {"a b", "character ' '"},
        {"x\\y", "character '\\'"},
        {"a\nb", "character '?'"},
        {std::string(33, 'a'), "33 bytes, at most 32"},
        {std::string(40, 'm'), "40 bytes, at most 32"},
    };
    for (const auto& [name, why] : bad) {
        const Status s = tracker::check_model_name(name);
        EXPECT_FALSE(s.ok()) << name;
        EXPECT_NE(s.error().find(why), std::string::npos) << name << ": " << s.error();
    }
}

TEST(FacecapdModels, ListTakesValidFcmFilesSortedAndNotesTheRest) {
    test::TempDir tmp;
    const fs::path dir = fs::path(tmp.path()) / "models";
    std::vector<std::string> notes;
    EXPECT_TRUE(list_models(dir, notes).empty());
    ASSERT_EQ(notes.size(), 1u);
    EXPECT_NE(notes[0].find("no models folder"), std::string::npos);
    fs::create_directories(dir / "sub.fcm");  // a folder, not a model
    for (const char* f : {"zoe.fcm", "ana.fcm", "bad name.fcm", "notes.txt", ".x.fcm"}) {
        std::ofstream(dir / f) << "bytes";
    }
    notes.clear();
    const auto m = list_models(dir, notes);
    ASSERT_EQ(m.size(), 2u);
    EXPECT_EQ(m[0].name, "ana");
    EXPECT_EQ(m[1].name, "zoe");
    EXPECT_EQ(m[0].path, dir / "ana.fcm");
    EXPECT_EQ(m[0].size, 5u);
    EXPECT_GT(m[0].mtime_ns, 0);
    EXPECT_EQ(notes.size(), 2u);  // "bad name" and ".x"
    notes.clear();
    EXPECT_EQ(list_models(dir, notes, 1).size(), 1u);
    ASSERT_EQ(notes.size(), 3u);
    EXPECT_NE(notes.back().find("more than 1 models"), std::string::npos) << notes.back();
}

// An empty slot: nothing to track with until a selection; a bundle that does not load leaves it empty.
TEST(FacecapdModels, AnEmptySlotWaitsForASelection) {
    ModelSlot slot{TrackingOptions{}};
    EXPECT_FALSE(slot.has_model());
    EXPECT_EQ(slot.startup_bundle(), nullptr);
    EXPECT_EQ(slot.active_name(), "");
    EXPECT_TRUE(slot.au_names().empty());
    EXPECT_EQ(slot.model_path(), "");
    slot.begin_take();  // no model: nothing happens
    test::TempDir tmp;
    std::ofstream(tmp.file("broken.fcm")) << "not a bundle";
    const Status s = slot.select("broken", tmp.file("broken.fcm"));
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().find("broken"), std::string::npos) << s.error();
    EXPECT_FALSE(slot.has_model());

    // The catalog offers what the folder holds and no start-up model.
    fs::create_directories(tmp.file("models"));
    ModelCatalog catalog(tmp.file("models"), ModelEntry{}, slot);
    catalog.refresh();
    EXPECT_TRUE(catalog.names().empty());
    EXPECT_EQ(catalog.active_index(), -1);
    std::ofstream(tmp.file("models/ana.fcm")) << "bytes";
    catalog.refresh();
    EXPECT_EQ(catalog.names(), std::vector<std::string>{"ana"});
    EXPECT_FALSE(catalog.select("ana").ok());  // not a bundle: refused, still no model
    EXPECT_FALSE(slot.has_model());
}

// The board's tracker keys reach the tracker's configuration (the shipped host-sim board, its frames folder
// replaced so that no data is needed).
TEST(FacecapdConfig, TrackerKeysReachTheTracker) {
    test::TempDir tmp;
    DaemonArgs a;
    a.board_file = fs::path(FACECAP_SOURCE_DIR) / "board/boards/host-sim.yaml";
    a.overrides = {"camera.sim.path=" + tmp.path()};
    const DaemonConfig defaults = resolve_config(a);
    EXPECT_EQ(defaults.tracking.config.au_limit, 0.0);
    EXPECT_EQ(defaults.tracking.config.max_iterations, 20);
    a.overrides.push_back("tracker.au_limit=0.75");
    a.overrides.push_back("tracker.max_iterations=7");
    const DaemonConfig set = resolve_config(a);
    EXPECT_EQ(set.tracking.config.au_limit, 0.75);
    EXPECT_EQ(set.tracking.config.max_iterations, 7);
    a.overrides.back() = "tracker.au_limit=-1";
    try {
        resolve_config(a);
        ADD_FAILURE() << "a negative AU limit was accepted";
    } catch (const ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("tracker.au_limit: '-1' is not allowed"), std::string::npos)
            << e.what();
    }
}

// The control socket's `hold SECONDS` (the sim button held down, a long press).
TEST(FacecapdCommands, HoldSecondsAreChecked) {
    EXPECT_EQ(parse_hold_seconds("2.5"), 2'500'000'000);
    EXPECT_EQ(parse_hold_seconds("  0 "), 0);
    EXPECT_EQ(parse_hold_seconds("3600"), 3'600'000'000'000);
    for (const char* bad : {"soon", "", "-1", "3601", "2.5s", "nan"}) {
        try {
            parse_hold_seconds(bad);
            ADD_FAILURE() << "accepted '" << bad << "'";
        } catch (const std::invalid_argument& e) {
            EXPECT_EQ(std::string(e.what()), "error hold: expected SECONDS (0..3600), got '" + std::string(bad) + "'");
        }
    }
}

// Issue 22 defect 8: take text from a client (SCENE register, control socket) with a newline, ESC or bad
// UTF-8 never reaches the log or the status line raw; the final log sink escapes every control character.
TEST(FacecapdController, ClientTextCannotForgeLogLines) {
    Fixture f;
    const std::string scene = "kitchen\nfacecapd: state=idle (forged)\x1b[31m\xff";
    f.controller.set_take({scene, "7\r", "Ana\x7f"}, "modbus");
    ASSERT_FALSE(f.log.empty());
    for (const std::string& line : {f.log.back(), f.controller.status_line()}) {
        for (const char ch : line) {
            const auto c = static_cast<unsigned char>(ch);
            EXPECT_TRUE(c >= 0x20 && c != 0x7f) << "raw control character " << int(c) << " in: " << line;
        }
        EXPECT_NE(line.find("kitchen\\nfacecapd: state=idle (forged)\\u001b[31m?\""), std::string::npos) << line;
    }
    EXPECT_EQ(f.controller.next_take().scene, scene);  // the session files keep the text (escaped there)
    EXPECT_EQ(printable_log_line("a\nb\x1b[0mc\x7f\td"), "a\\x0ab\\x1b[0mc\\x7f\\x09d");
    EXPECT_EQ(printable_log_line("plain UTF-8 \xc3\xa9"), "plain UTF-8 \xc3\xa9");
}
