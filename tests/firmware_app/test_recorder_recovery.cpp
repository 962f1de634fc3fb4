// Recovery: kill -9 mid-session keeps every row up to the last fsync; cut or damaged files never stop it.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/recorder.hpp"
#include "facecap/session/recovery.hpp"
#include "facecap/session/rows_file.hpp"
#include "test_recorder_util.hpp"

using namespace facecap::session;
using namespace facecap::test;
namespace fs = std::filesystem;
using facecap::session::internal::parse_yaml;

namespace {

// Child: records up to `frames` rows (events and transport counters along the way), reporting every
// durable seq on `report_fd` after its fsync returned, then kills itself with SIGKILL. Never returns.
[[noreturn]] void record_then_die(const fs::path& root, std::uint64_t frames, int report_fd) {
    try {
        RecorderOptions opt;
        opt.on_sync = [report_fd](std::uint64_t seq, std::uint64_t) {
            if (::write(report_fd, &seq, sizeof seq) != sizeof seq) _exit(3);
        };
        SessionRecorder rec = SessionRecorder::open_new(root, test_info(), opt);
        for (std::uint64_t s = 0; s < frames; ++s) {
            rec.append(test_row(s));
            if (s % 10 == 0) rec.set_transport_counters("udp", s, s / 10);
            if (s % 50 == 0) rec.event("checkpoint " + std::to_string(s));
            if (rec.failed()) _exit(4);
        }
        ::raise(SIGKILL);  // mid-session: never closed
    } catch (...) {
        _exit(5);
    }
    _exit(6);
}

struct ChildRun {
    int status = 0;
    std::vector<std::uint64_t> synced;  // seqs reported durable, in order
};

// Forks the recorder child; kills it `kill_after` after its first fsync unless it dies by itself first.
ChildRun run_child(const fs::path& root, std::uint64_t frames, std::chrono::microseconds kill_after) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
    pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        ::close(fds[0]);
        record_then_die(root, frames, fds[1]);
    }
    ::close(fds[1]);
    ChildRun run;
    std::uint64_t seq = 0;
    if (kill_after.count() > 0) {
        // Wait for the first durable batch, so the kill lands mid-recording rather than during open.
        if (::read(fds[0], &seq, sizeof seq) == sizeof seq) run.synced.push_back(seq);
        std::this_thread::sleep_for(kill_after);
        ::kill(pid, SIGKILL);
    }
    while (::read(fds[0], &seq, sizeof seq) == sizeof seq) run.synced.push_back(seq);
    ::close(fds[0]);
    ::waitpid(pid, &run.status, 0);
    return run;
}

// Checks a recovered session against the synthetic take: rows are exactly test_row(0..n-1).
void expect_recovered_prefix(const RecoveredSession& r, std::uint64_t at_least) {
    const fs::path rows_path = r.dir / "frames.csv";
    RowsScan scan;
    auto rows = read_rows_file(rows_path, &scan);
    EXPECT_TRUE(scan.header_ok);
    EXPECT_EQ(scan.bytes_dropped, 0u) << "frames.csv not clean after recovery";
    EXPECT_EQ(rows.size(), r.rows_kept);
    EXPECT_GE(rows.size(), at_least);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        if (row_text(rows[i]) != row_text(test_row(i))) {
            ADD_FAILURE() << "row " << i << " differs: " << row_text(rows[i]);
            break;
        }
    }
    auto mp = parse_yaml(slurp(r.dir / "manifest.yaml"));
    ASSERT_TRUE(mp.complete) << mp.problem;
    EXPECT_EQ(mp.root.get("status"), "recovered");
    const auto* counters = mp.root.find("counters");
    ASSERT_NE(counters, nullptr);
    EXPECT_EQ(counters->get("frames_captured"), std::to_string(rows.size()));
    EXPECT_EQ(r.summary.status, "recovered");
    EXPECT_EQ(r.summary.frames_captured, rows.size());
    std::string json = slurp(r.dir / "summary.json");
    EXPECT_NE(json.find("\"frames_captured\": " + std::to_string(rows.size()) + ","), std::string::npos);
    EXPECT_NE(json.find("\"status\": \"recovered\""), std::string::npos);
    std::string events = slurp(r.dir / "events.log");
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.back(), '\n');
    EXPECT_NE(events.find("session recovered: kept " + std::to_string(rows.size()) + " rows"),
              std::string::npos);
}

}  // namespace

TEST(SessionRecovery, KillDashNineMidSessionKeepsEveryRowUpToTheLastFsync) {
    ScratchDir tmp("kill");
    ChildRun run = run_child(tmp.path(), 137, std::chrono::microseconds(0));
    ASSERT_TRUE(WIFSIGNALED(run.status) && WTERMSIG(run.status) == SIGKILL) << "child status " << run.status;
    ASSERT_EQ(run.synced, (std::vector<std::uint64_t>{24, 49, 74, 99, 124}));

    std::vector<std::string> log;
    auto recovered = recover_sessions(tmp.path(), [&](std::string_view l) { log.emplace_back(l); });
    ASSERT_EQ(recovered.size(), 1u);
    const RecoveredSession& r = recovered[0];
    EXPECT_TRUE(r.ok);
    // The power-loss guarantee is rows 0..124; a killed process loses nothing it wrote, so all 137 are there.
    expect_recovered_prefix(r, 125);
    EXPECT_EQ(r.rows_kept, 137u);
    EXPECT_EQ(r.summary.transports.at("udp"), (TransportCounters{120, 12}));  // the last synced counters
    EXPECT_FALSE(log.empty());
    EXPECT_TRUE(recover_sessions(tmp.path()).empty());  // done once
}

TEST(SessionRecovery, KillAtRandomMomentsNeverLosesASyncedRow) {
    std::mt19937 rng(1234);
    int mid_session_kills = 0;
    for (int trial = 0; trial < 6; ++trial) {
        ScratchDir tmp("killrand");
        auto delay = std::chrono::microseconds(rng() % 40'000);
        ChildRun run = run_child(tmp.path(), 1'000'000, delay);
        SCOPED_TRACE("trial " + std::to_string(trial) + ", killed after " + std::to_string(delay.count()) +
                     " us");
        ASSERT_TRUE(WIFSIGNALED(run.status) && WTERMSIG(run.status) == SIGKILL) << run.status;
        auto recovered = recover_sessions(tmp.path());
        ASSERT_EQ(recovered.size(), 1u);
        ASSERT_FALSE(run.synced.empty());
        std::uint64_t must_have = run.synced.empty() ? 0 : run.synced.back() + 1;
        expect_recovered_prefix(recovered[0], must_have);
        mid_session_kills += recovered[0].rows_kept < 1'000'000;
    }
    EXPECT_EQ(mid_session_kills, 6);  // every kill landed mid-recording, or this test proves nothing
}

namespace {

// An open session as a crash leaves it: 300 rows, events, transport counters; recorder still running.
struct OpenSessionTemplate {
    ScratchDir tmp{"tmpl"};
    fs::path dir;  // copy of the open session folder
    std::string id;
    OpenSessionTemplate() {
        SessionRecorder rec = SessionRecorder::open_new(tmp.path() / "live", test_info());
        for (std::uint64_t s = 0; s < 300; ++s) {
            rec.append(test_row(s));
            if (s % 10 == 0) rec.set_transport_counters("udp", s, 1);
            if (s % 40 == 0) rec.event("checkpoint " + std::to_string(s));
        }
        rec.sync();
        id = rec.id();
        dir = tmp.path() / "template" / id;
        fs::create_directories(dir.parent_path());
        fs::copy(rec.dir(), dir, fs::copy_options::recursive);
        rec.close();
    }
};

}  // namespace

TEST(SessionRecovery, TruncatingAnyFileAtRandomOffsetsNeverStopsRecovery) {
    OpenSessionTemplate t;
    const std::string csv = slurp(t.dir / "frames.csv");
    const std::size_t header_len = csv.find('\n') + 1;
    ASSERT_EQ(count_char(csv, '\n'), 301u);
    const std::vector<std::string> files = {"frames.csv", "manifest.yaml", "events.log", "transports.csv"};
    std::mt19937_64 rng(99);
    ScratchDir work("trunc");
    for (int i = 0; i < 160; ++i) {
        const fs::path root = work.path() / std::to_string(i);
        const fs::path dir = root / t.id;
        fs::create_directories(root);
        fs::copy(t.dir, dir, fs::copy_options::recursive);
        // Cut one file (i < 120) or all four (the rest) at random offsets, including 0 and the full size.
        std::size_t rows_cut_at = csv.size();
        for (std::size_t f = 0; f < files.size(); ++f) {
            if (i < 120 && f != static_cast<std::size_t>(i) % files.size()) continue;
            const fs::path p = dir / files[f];
            std::uintmax_t size = fs::file_size(p);
            std::uintmax_t cut = i % 40 == 0 ? 0 : i % 40 == 1 ? size : rng() % (size + 1);
            fs::resize_file(p, cut);
            if (f == 0) rows_cut_at = cut;
        }
        SCOPED_TRACE("iteration " + std::to_string(i) + ", frames.csv cut at " + std::to_string(rows_cut_at));
        std::size_t complete_rows = 0;
        if (rows_cut_at >= header_len) complete_rows = count_char(csv.substr(0, rows_cut_at), '\n') - 1;

        auto recovered = recover_sessions(root);
        ASSERT_EQ(recovered.size(), 1u);
        const RecoveredSession& r = recovered[0];
        EXPECT_TRUE(r.ok);
        EXPECT_EQ(r.rows_kept, complete_rows);
        expect_recovered_prefix(r, complete_rows);
        EXPECT_TRUE(recover_sessions(root).empty());
        fs::remove_all(root);
    }
}

TEST(SessionRecovery, DamagedBytesAndZeroFilledTailsAreDroppedNotFatal) {
    OpenSessionTemplate t;
    const std::string csv = slurp(t.dir / "frames.csv");
    std::mt19937_64 rng(5);
    ScratchDir work("garbage");
    for (int i = 0; i < 60; ++i) {
        const fs::path root = work.path() / std::to_string(i);
        const fs::path dir = root / t.id;
        fs::create_directories(root);
        fs::copy(t.dir, dir, fs::copy_options::recursive);
        std::string damaged = csv;
        std::size_t first_bad = damaged.size();
        if (i % 3 == 0) {
            // Power loss on a file system that leaves zeros after the last durable block.
            damaged.append(4096, '\0');
        } else {
            // Random bytes (newlines and NULs included) over a random span.
            std::size_t at = rng() % damaged.size(), len = 1 + rng() % 200;
            first_bad = at;
            for (std::size_t k = at; k < std::min(damaged.size(), at + len); ++k)
                damaged[k] = static_cast<char>(rng() % 4 == 0 ? '\n' : rng() % 256);
        }
        spit(dir / "frames.csv", damaged);
        if (i % 2 == 1) spit(dir / "manifest.yaml", std::string(100, '\xff') + "\n");
        SCOPED_TRACE("iteration " + std::to_string(i));

        auto recovered = recover_sessions(root);
        ASSERT_EQ(recovered.size(), 1u);
        const RecoveredSession& r = recovered[0];
        // Every row wholly before the first damaged byte survives.
        std::size_t intact =
            first_bad < csv.find('\n') + 1 ? 0 : count_char(csv.substr(0, first_bad), '\n') - 1;
        RowsScan scan;
        auto rows = read_rows_file(dir / "frames.csv", &scan);
        EXPECT_EQ(scan.bytes_dropped, 0u);
        EXPECT_EQ(rows.size(), r.rows_kept);
        ASSERT_GE(rows.size(), std::min<std::size_t>(intact, rows.size()));
        for (std::size_t k = 0; k < intact && k < rows.size(); ++k)
            EXPECT_EQ(row_text(rows[k]), row_text(test_row(k)));
        if (i % 3 == 0) {
            EXPECT_EQ(r.rows_kept, 300u);
            EXPECT_EQ(r.bytes_dropped, 4096u);
        } else {
            EXPECT_GE(r.rows_kept, intact);
        }
        auto mp = parse_yaml(slurp(dir / "manifest.yaml"));
        ASSERT_TRUE(mp.complete) << mp.problem;
        EXPECT_EQ(mp.root.get("status"), "recovered");
        EXPECT_EQ(r.manifest_damaged, i % 2 == 1);
        EXPECT_TRUE(recover_sessions(root).empty());
    }
}

// Issue 22 defect 3: a damaged frames.csv header loses the header line only; every complete, valid row
// after it is kept (AU columns from the manifest, or from the rows themselves when that is damaged too).
TEST(SessionRecovery, DamagedHeaderAloneKeepsEveryRow) {
    OpenSessionTemplate t;
    const std::string csv = slurp(t.dir / "frames.csv");
    const std::size_t header_len = csv.find('\n') + 1;
    ScratchDir work("header");
    for (int manifest_damaged = 0; manifest_damaged < 2; ++manifest_damaged) {
        for (const std::string& header : {std::string("\xff\xfe garbage"), std::string(header_len - 1, '\0'),
                                          csv.substr(0, header_len / 2)}) {
            SCOPED_TRACE("manifest damaged " + std::to_string(manifest_damaged) + ", header of " +
                         std::to_string(header.size()) + " bytes");
            const fs::path root = work.path() / "r";
            const fs::path dir = root / t.id;
            fs::remove_all(root);
            fs::create_directories(root);
            fs::copy(t.dir, dir, fs::copy_options::recursive);
            spit(dir / "frames.csv", header + "\n" + csv.substr(header_len));
            if (manifest_damaged) spit(dir / "manifest.yaml", std::string(100, '\xff') + "\n");
            auto recovered = recover_sessions(root);
            ASSERT_EQ(recovered.size(), 1u);
            const RecoveredSession& r = recovered[0];
            EXPECT_TRUE(r.ok);
            EXPECT_EQ(r.rows_kept, 300u);
            EXPECT_EQ(r.lines_dropped, 1u);
            expect_recovered_prefix(r, 300);
            RowsScan scan;
            read_rows_file(dir / "frames.csv", &scan);
            if (!manifest_damaged) {
                EXPECT_EQ(scan.au_names, test_au_names());
            }
            EXPECT_EQ(scan.au_names.size(), 4u);
            EXPECT_TRUE(recover_sessions(root).empty());
        }
    }
}

// Found by fuzz_recovery (issue 22): damaged complete lines after the last valid row stayed in frames.csv
// (only a cut-off last line was cut away), so the recovered file was not clean.
TEST(SessionRecovery, DamagedCompleteLinesAfterTheLastRowAreCutAway) {
    OpenSessionTemplate t;
    const std::string csv = slurp(t.dir / "frames.csv");
    ScratchDir work("tail");
    const fs::path root = work.path() / "r";
    const fs::path dir = root / t.id;
    fs::create_directories(root);
    fs::copy(t.dir, dir, fs::copy_options::recursive);
    spit(dir / "frames.csv",
         csv + "300,x,0,0,1,2,3\n\xff\xfe garbage\n" + row_text(test_row(301)).substr(0, 20) + "\n");
    auto recovered = recover_sessions(root);
    ASSERT_EQ(recovered.size(), 1u);
    EXPECT_TRUE(recovered[0].ok);
    EXPECT_EQ(recovered[0].rows_kept, 300u);
    EXPECT_EQ(recovered[0].lines_dropped, 3u);
    expect_recovered_prefix(recovered[0], 300);
    EXPECT_EQ(slurp(dir / "frames.csv"), csv);
    EXPECT_TRUE(recover_sessions(root).empty());
}

// Found by fuzz_recovery (issue 22): with the header damaged, a damaged manifest's AU name holding a comma
// became frames.csv columns, so the recovered file read back as other columns and lost its rows.
TEST(SessionRecovery, ManifestAuNamesThatCannotNameColumnsAreNotUsed) {
    OpenSessionTemplate t;
    const std::string csv = slurp(t.dir / "frames.csv");
    std::string manifest = slurp(t.dir / "manifest.yaml");
    const std::size_t at = manifest.find("au_names:");
    ASSERT_NE(at, std::string::npos);
    manifest.replace(at, manifest.find('\n', at) - at, R"(au_names: ["AU1,x", "AU2", "AU3", "AU4"])");
    ScratchDir work("au_names");
    const fs::path root = work.path() / "r";
    const fs::path dir = root / t.id;
    fs::create_directories(root);
    fs::copy(t.dir, dir, fs::copy_options::recursive);
    spit(dir / "frames.csv", "\xff\xfe garbage" + csv.substr(csv.find('\n')));
    spit(dir / "manifest.yaml", manifest);
    auto recovered = recover_sessions(root);
    ASSERT_EQ(recovered.size(), 1u);
    EXPECT_TRUE(recovered[0].ok);
    EXPECT_EQ(recovered[0].rows_kept, 300u);
    RowsScan scan;
    const auto rows = read_rows_file(dir / "frames.csv", &scan);
    EXPECT_EQ(rows.size(), 300u);
    EXPECT_EQ(scan.bytes_dropped, 0u);
    ASSERT_EQ(scan.au_names.size(), 4u);
    auto mp = parse_yaml(slurp(dir / "manifest.yaml"));
    ASSERT_NE(mp.root.find("au_names"), nullptr);
    EXPECT_EQ(mp.root.find("au_names")->list, scan.au_names);  // the manifest now names frames.csv's columns
    EXPECT_TRUE(recover_sessions(root).empty());
}

TEST(SessionRecovery, MissingFilesAndLeftoversAreRepaired) {
    OpenSessionTemplate t;
    ScratchDir work("missing");
    // Manifest gone, but its complete temporary copy is there (crash between write and rename).
    {
        const fs::path root = work.path() / "a";
        const fs::path dir = root / t.id;
        fs::create_directories(root);
        fs::copy(t.dir, dir, fs::copy_options::recursive);
        fs::rename(dir / "manifest.yaml", dir / "manifest.yaml.tmp");
        auto r = recover_sessions(root);
        ASSERT_EQ(r.size(), 1u);
        EXPECT_FALSE(r[0].manifest_damaged);
        EXPECT_FALSE(fs::exists(dir / "manifest.yaml.tmp"));
        auto mp = parse_yaml(slurp(dir / "manifest.yaml"));
        EXPECT_EQ(mp.root.get("board"), "host-sim");  // the original information survived
        expect_recovered_prefix(r[0], 300);
    }
    // Everything but the rows gone.
    {
        const fs::path root = work.path() / "b";
        const fs::path dir = root / t.id;
        fs::create_directories(root);
        fs::copy(t.dir, dir, fs::copy_options::recursive);
        for (const char* f : {"manifest.yaml", "events.log", "transports.csv"}) fs::remove(dir / f);
        auto r = recover_sessions(root);
        ASSERT_EQ(r.size(), 1u);
        EXPECT_TRUE(r[0].manifest_damaged);
        EXPECT_TRUE(r[0].summary.transports.empty());
        expect_recovered_prefix(r[0], 300);
        EXPECT_EQ(r[0].rows_kept, 300u);
    }
    // No rows file at all: an empty one with the manifest's columns.
    {
        const fs::path root = work.path() / "c";
        const fs::path dir = root / t.id;
        fs::create_directories(root);
        fs::copy(t.dir, dir, fs::copy_options::recursive);
        fs::remove(dir / "frames.csv");
        auto r = recover_sessions(root);
        ASSERT_EQ(r.size(), 1u);
        expect_recovered_prefix(r[0], 0);
        EXPECT_EQ(slurp(dir / "frames.csv"), rows_header(test_au_names()) + "\n");
    }
    // Folders that are not sessions, and a missing root, are left alone.
    {
        const fs::path root = work.path() / "d";
        fs::create_directories(root / "notes");
        spit(root / "notes" / "readme.txt", "x");
        EXPECT_TRUE(recover_sessions(root).empty());
        EXPECT_TRUE(recover_sessions(work.path() / "nope").empty());
        EXPECT_TRUE(fs::exists(root / "notes" / "readme.txt"));
    }
}

TEST(SessionRecovery, TrainingTakeFilesAreCutToTheFramesCompleteInBoth) {
    OpenSessionTemplate t;
    ScratchDir work("training");
    const fs::path root = work.path() / "r";
    const fs::path dir = root / t.id;
    fs::create_directories(root);
    fs::copy(t.dir, dir, fs::copy_options::recursive);
    fs::create_directories(dir / "training");
    // 4x2 mono frames: header, then "FRAME\n" + 8 bytes each; 3 whole frames and half of a fourth, while the
    // index has 4 complete lines and a cut-off fifth.
    const std::string header = "YUV4MPEG2 W4 H2 F25:1 Ip A1:1 Cmono\n";
    std::string y4m = header;
    for (int f = 0; f < 3; ++f) y4m += "FRAME\n" + std::string(8, static_cast<char>('a' + f));
    y4m += "FRAME\nzz";
    spit(dir / "training/frames.y4m", y4m);
    spit(dir / "training/frames.csv",
         "index,sequence,monotonic_ns,realtime_ns\n0,10,1,2\n1,11,3,4\n2,12,5,6\n3,13,7,8\n4,1");
    // The manifest as a training take writes it at the start: frames 0 until the close.
    auto mp0 = parse_yaml(slurp(dir / "manifest.yaml"));
    ASSERT_TRUE(mp0.complete);
    auto training = facecap::session::internal::YamlNode::new_map();
    training.set("frames_file", facecap::session::internal::YamlNode::str("training/frames.y4m"));
    training.set("frames", facecap::session::internal::YamlNode::plain("0"));
    mp0.root.set("kind", facecap::session::internal::YamlNode::plain("training"));
    mp0.root.set("training", std::move(training));
    spit(dir / "manifest.yaml", facecap::session::internal::emit_yaml(mp0.root));
    auto r = recover_sessions(root);
    ASSERT_EQ(r.size(), 1u);
    // Issue 22 defect 11: the recovered manifest counts the frames kept, not the 0 of the start.
    auto mp = parse_yaml(slurp(dir / "manifest.yaml"));
    ASSERT_TRUE(mp.complete) << mp.problem;
    const auto* tr = mp.root.find("training");
    ASSERT_NE(tr, nullptr);
    EXPECT_EQ(tr->get("frames"), "3");
    EXPECT_EQ(tr->get("frames_file"), "training/frames.y4m");
    EXPECT_EQ(slurp(dir / "training/frames.y4m"), y4m.substr(0, header.size() + 3 * 14));
    EXPECT_EQ(slurp(dir / "training/frames.csv"),
              "index,sequence,monotonic_ns,realtime_ns\n0,10,1,2\n1,11,3,4\n2,12,5,6\n");
    bool noted = false;
    for (const auto& n : r[0].notes)
        noted = noted || n.find("kept 3 frames complete in both") != std::string::npos;
    EXPECT_TRUE(noted);
    // Run twice: nothing more to do.
    EXPECT_TRUE(recover_sessions(root).empty());
}
