// SessionRecorder: files and their contents, fsync policy, write errors (injected and a real full tmpfs).
#include <sys/mount.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>

#include <gtest/gtest.h>

#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/recorder.hpp"
#include "facecap/session/recovery.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/session/session_id.hpp"
#include "test_recorder_util.hpp"

using namespace facecap::session;
using namespace facecap::test;
namespace fs = std::filesystem;
using facecap::session::internal::parse_yaml;
using facecap::session::internal::YamlNode;

namespace {

// The number after "key": in a JSON text, or NaN when absent / null.
double json_value(const std::string& json, const std::string& key) {
    std::size_t at = json.find("\"" + key + "\": ");
    if (at == std::string::npos) return std::nan("absent");
    const char* p = json.c_str() + at + key.size() + 4;
    if (std::strncmp(p, "null", 4) == 0) return std::nan("null");
    return std::strtod(p, nullptr);
}

const YamlNode& child(const YamlNode& n, const std::string& key) {
    static const YamlNode empty;
    const YamlNode* c = n.find(key);
    return c ? *c : empty;
}

// Nearest-rank quantile of the latencies of `rows`, truncated to 0.01 ms.
double reference_quantile_ms(const std::vector<FrameRow>& rows, std::size_t permille) {
    std::vector<std::int64_t> v;
    for (const auto& r : rows)
        if (r.done_ns != 0) v.push_back(r.done_ns - r.mono_ns);
    std::sort(v.begin(), v.end());
    std::size_t k = std::max<std::size_t>(1, (permille * v.size() + 999) / 1000);
    return static_cast<double>(v[k - 1] / 10'000 * 10'000) / 1e6;
}

void expect_same_row(const FrameRow& want, const FrameRow& got) {
    EXPECT_EQ(got.seq, want.seq);
    EXPECT_EQ(got.stem, want.stem);
    EXPECT_EQ(got.state, want.state);
    EXPECT_EQ(got.view, want.view);
    EXPECT_EQ(got.mono_ns, want.mono_ns);
    EXPECT_EQ(got.real_ns, want.real_ns);
    EXPECT_EQ(got.done_ns, want.done_ns);
    EXPECT_EQ(got.has_timecode, want.has_timecode);
    EXPECT_EQ(got.timecode, want.timecode);
    EXPECT_EQ(got.tc_flag, want.tc_flag);
    ASSERT_EQ(got.au.size(), want.au.size());
    if (want.state == FrameState::Dropped) {  // dropped: no parameters recorded
        EXPECT_TRUE(std::isnan(got.rx) && std::isnan(got.scale) && std::isnan(got.residual));
        EXPECT_TRUE(std::isnan(got.au[0]));
        EXPECT_EQ(got.iterations, 0);
        return;
    }
    EXPECT_EQ(got.rx, want.rx);  // exact: shortest round-trip text
    EXPECT_EQ(got.ry, want.ry);
    EXPECT_EQ(got.rz, want.rz);
    EXPECT_EQ(got.scale, want.scale);
    EXPECT_EQ(got.tx, want.tx);
    EXPECT_EQ(got.ty, want.ty);
    for (std::size_t i = 0; i < want.au.size(); ++i) EXPECT_EQ(got.au[i], want.au[i]);
    EXPECT_EQ(got.residual, want.residual);
    EXPECT_EQ(got.iterations, want.iterations);
}

}  // namespace

TEST(SessionRecorder, RecordsRowsManifestEventsAndSummary) {
    ScratchDir tmp("rec");
    const fs::path root = tmp.path() / "SESSIONS";
    std::vector<FrameRow> rows;
    for (std::uint64_t s = 0; s < 100; ++s) rows.push_back(test_row(s));
    Summary sum;
    std::string id;
    {
        SessionRecorder rec = SessionRecorder::open_new(root, test_info());
        id = rec.id();
        EXPECT_EQ(rec.dir(), root / id);
        EXPECT_GT(rec.free_bytes_at_start(), 0u);
        for (const auto& r : rows) rec.append(r);
        rec.event("operator note: line one\nline two");
        rec.set_transport_counters("udp", 97, 3);
        rec.set_transport_counters("modbus_tcp", 100, 0);
        sum = rec.close({{"error_measure", 0.0425}, {"BadKey", 1.0}, {"fps", 99.0}});
        EXPECT_TRUE(rec.closed());
        EXPECT_FALSE(rec.failed());
    }
    EXPECT_TRUE(sum.files_ok) << sum.error;
    auto parts = parse_session_id(id);
    ASSERT_TRUE(parts.has_value()) << id;
    EXPECT_EQ(id, "20240601-100000-hmc01-0001");

    // frames.csv: exact header, every row back field by field.
    const fs::path dir = root / id;
    std::string csv = slurp(dir / "frames.csv");
    EXPECT_EQ(
        csv.substr(0, csv.find('\n')),
        "seq,stem,state,view,mono_ns,real_ns,rx,ry,rz,scale,tx,ty,AU10,AU20,AU23_24,AU41,residual,iterations,"
        "latency_ms,timecode,tc_flag");
    RowsScan scan;
    std::vector<FrameRow> back = read_rows_file(dir / "frames.csv", &scan);
    EXPECT_EQ(scan.lines_dropped, 0u);
    EXPECT_EQ(scan.bytes_dropped, 0u);
    ASSERT_EQ(back.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
        SCOPED_TRACE("row " + std::to_string(i));
        expect_same_row(rows[i], back[i]);
    }
    // A stem with ',' and '"' is quoted CSV; a latency is exact in ms.
    EXPECT_NE(csv.find("\n3,\"take,\"\"odd\"\"_3\","), std::string::npos);
    EXPECT_NE(csv.find(",15.919000,01:07:13;01,1\n"), std::string::npos)
        << "seq 1: 8 ms + 7919 us, drop-frame timecode, flag repeated";
    EXPECT_NE(csv.find("\n5,,"), std::string::npos);
    EXPECT_NE(csv.find(",,\n6,"), std::string::npos) << "seq 5 has no timecode: both columns empty";
    EXPECT_EQ(csv.find("\n0,,0,0,5000000000,"), csv.find('\n'));  // seq 0: empty stem
    std::string row0 = csv.substr(csv.find('\n') + 1, csv.find("\n1,") - csv.find('\n'));
    EXPECT_EQ(row0.substr(row0.size() - 16), ",,00:00:00:00,0\n")
        << "seq 0 never reached a transport: empty latency";

    // Counters, computed here from the inputs.
    std::uint64_t tracked = 0, dropped = 0;
    for (const auto& r : rows) {
        tracked += r.state == FrameState::Tracking;
        dropped += r.state == FrameState::Dropped;
    }
    EXPECT_EQ(sum.status, "closed");
    EXPECT_EQ(sum.frames_captured, 100u);
    EXPECT_EQ(sum.frames_tracked, tracked);
    EXPECT_EQ(sum.frames_dropped, dropped);
    std::uint64_t repeated = 0, skipped = 0;
    for (const auto& r : rows) {
        repeated += r.has_timecode && r.tc_flag == facecap::TimecodeFlag::Repeated;
        skipped += r.has_timecode && r.tc_flag == facecap::TimecodeFlag::Skipped;
    }
    EXPECT_GT(repeated, 0u);
    EXPECT_EQ(sum.timecode_repeated, repeated);
    EXPECT_EQ(sum.timecode_skipped, skipped);
    EXPECT_NEAR(sum.fps, 30.0, 1e-6);
    EXPECT_DOUBLE_EQ(sum.latency_ms_p50, reference_quantile_ms(rows, 500));
    EXPECT_DOUBLE_EQ(sum.latency_ms_p99, reference_quantile_ms(rows, 990));
    EXPECT_EQ(sum.transports.at("udp"), (TransportCounters{97, 3}));

    // summary.json: the required keys with the same values; only the valid extra key.
    std::string json = slurp(dir / "summary.json");
    for (const char* k : {"frames_captured", "frames_tracked", "frames_dropped", "fps", "latency_ms_p50",
                          "latency_ms_p99", "transports"})
        EXPECT_NE(json.find(std::string("\"") + k + "\": "), std::string::npos) << k;
    EXPECT_EQ(json_value(json, "frames_captured"), 100.0);
    EXPECT_EQ(json_value(json, "frames_tracked"), static_cast<double>(tracked));
    EXPECT_EQ(json_value(json, "latency_ms_p50"), sum.latency_ms_p50);
    EXPECT_EQ(json_value(json, "latency_ms_p99"), sum.latency_ms_p99);
    EXPECT_NEAR(json_value(json, "fps"), 30.0, 1e-6);
    EXPECT_EQ(json_value(json, "error_measure"), 0.0425);
    EXPECT_EQ(json.find("BadKey"), std::string::npos);
    EXPECT_NE(json.find("\"udp\": {\"sent\": 97, \"lost\": 3}"), std::string::npos) << json;
    EXPECT_NE(json.find("\"modbus_tcp\": {\"sent\": 100, \"lost\": 0}"), std::string::npos) << json;
    EXPECT_EQ(count_char(json, '{'), count_char(json, '}'));

    // manifest.yaml: complete, closed, with the take metadata and camera settings verbatim.
    auto mp = parse_yaml(slurp(dir / "manifest.yaml"));
    ASSERT_TRUE(mp.complete) << mp.problem;
    const YamlNode& m = mp.root;
    EXPECT_EQ(m.get("status"), "closed");
    EXPECT_EQ(m.get("session_id"), id);
    EXPECT_EQ(m.get("board"), "host-sim");
    EXPECT_EQ(child(m, "take").get("scene"), "kitchen, night");
    EXPECT_EQ(child(m, "take").get("actor"), "Ana \"the voice\" Lima");
    EXPECT_EQ(child(m, "camera").get("exposure"), "auto: \"fast\"");
    EXPECT_EQ(child(m, "camera").get("fps"), "30");
    EXPECT_EQ(child(m, "au_names").list, test_au_names());
    EXPECT_EQ(child(m, "counters").get("frames_captured"), "100");
    EXPECT_EQ(child(m, "start").get("utc"), "2024-06-01T10:00:00.000Z");
    EXPECT_EQ(child(child(m, "transports"), "udp").get("lost"), "3");
    EXPECT_GT(std::stoull(m.get("free_disk_bytes", "0")), 0u);

    // events.log: open, the note with its newline escaped, the ignored key, close.
    std::string events = slurp(dir / "events.log");
    EXPECT_NE(events.find("session open " + id), std::string::npos);
    EXPECT_NE(events.find("operator note: line one\\nline two\n"), std::string::npos);
    EXPECT_NE(events.find("extra key 'BadKey' ignored"), std::string::npos);
    EXPECT_NE(events.find("session closed: 100 frames"), std::string::npos);
    EXPECT_EQ(events.back(), '\n');

    EXPECT_FALSE(fs::exists(dir / "reserve"));
    EXPECT_FALSE(fs::exists(dir / "manifest.yaml.tmp"));
    EXPECT_TRUE(recover_sessions(root).empty());  // a closed session is left alone
}

TEST(SessionRecorder, IdsAreUniqueSortedAndSurviveAClockStepBack) {
    ScratchDir tmp("ids");
    SessionInfo info = test_info();
    std::vector<std::string> ids;
    for (std::int64_t real :
         {info.start_real_ns, info.start_real_ns, info.start_real_ns - std::int64_t{86'400'000'000'000}}) {
        info.start_real_ns = real;
        SessionRecorder rec = SessionRecorder::open_new(tmp.path(), info);
        ids.push_back(rec.id());
    }
    EXPECT_EQ(ids[0], "20240601-100000-hmc01-0001");
    EXPECT_EQ(ids[1], "20240601-100000-hmc01-0002");
    EXPECT_EQ(ids[2], "20240601-100000-hmc01-0003");  // clock a day behind: time held, number counts on
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
    EXPECT_EQ(make_session_id(0, "u", 12345), "19700101-000000-u-12345");
    EXPECT_FALSE(parse_session_id("20240601-100000-hmc-01-0001").has_value());
    EXPECT_FALSE(parse_session_id("notes").has_value());
    EXPECT_EQ(format_utc(1'717'236'000'123'456'789LL), "2024-06-01T10:00:00.123Z");
}

TEST(SessionRecorder, FsyncEvery25FramesOrOneSecondOfCaptureTime) {
    ScratchDir tmp("sync");
    std::vector<std::pair<std::uint64_t, std::uint64_t>> syncs;
    RecorderOptions opt;
    opt.on_sync = [&](std::uint64_t seq, std::uint64_t rows) { syncs.emplace_back(seq, rows); };
    SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
    // 30 fps: the frame rule fires first, every 25 frames.
    for (std::uint64_t s = 0; s < 80; ++s) rec.append(test_row(s));
    ASSERT_EQ(syncs.size(), 3u);
    EXPECT_EQ(syncs[0], std::make_pair(std::uint64_t{24}, std::uint64_t{25}));
    EXPECT_EQ(syncs[2], std::make_pair(std::uint64_t{74}, std::uint64_t{75}));
    EXPECT_EQ(rec.last_synced_seq(), std::optional<std::uint64_t>(74));
    // Every row is in the file already (written per row, fsynced per batch).
    EXPECT_EQ(read_rows_file(rec.dir() / "frames.csv").size(), 80u);
    EXPECT_EQ(rec.rows_written(), 80u);
    EXPECT_EQ(rec.rows_synced(), 75u);

    // 4 fps from here: the time rule fires once a row is 1 s of capture time after the last sync.
    syncs.clear();
    std::int64_t t = test_row(79).mono_ns;
    for (std::uint64_t s = 80; s < 92; ++s) {
        FrameRow r = test_row(s);
        t += 250'000'000;
        r.mono_ns = t;
        r.done_ns = t + 1'000'000;
        rec.append(r);
    }
    // The last sync was at row 74; rows 75..79 are 33 ms apart, then 250 ms steps: first due at row 83
    // (4 x 250 ms after row 79 >= 1 s after row 74), then every 4 rows.
    ASSERT_EQ(syncs.size(), 3u);
    EXPECT_EQ(syncs[0].first, 83u);
    EXPECT_EQ(syncs[1].first, 87u);
    EXPECT_EQ(syncs[2].first, 91u);

    // Idle: sync_if_due applies the time rule without new frames.
    rec.append(test_row(92));  // unsynced
    EXPECT_FALSE(rec.sync_if_due(t + 500'000'000));
    EXPECT_EQ(rec.last_synced_seq(), std::optional<std::uint64_t>(91));
    EXPECT_TRUE(rec.sync_if_due(t + 1'000'000'000));
    EXPECT_EQ(rec.last_synced_seq(), std::optional<std::uint64_t>(92));
    EXPECT_FALSE(rec.sync_if_due(t + 5'000'000'000));  // nothing pending
    rec.close();
}

namespace {

// write(2) with a byte budget shared by every file: a disk that fills up. Returns short writes at the edge.
struct ByteBudget {
    std::shared_ptr<std::int64_t> left = std::make_shared<std::int64_t>(0);
    std::function<ssize_t(int, const void*, std::size_t)> writer() const {
        auto l = left;
        return [l](int fd, const void* data, std::size_t size) -> ssize_t {
            if (*l <= 0) {
                errno = ENOSPC;
                return -1;
            }
            std::size_t n = std::min<std::size_t>(size, static_cast<std::size_t>(*l));
            ssize_t w = ::write(fd, data, n);
            if (w > 0) *l -= w;
            return w;
        };
    }
};

}  // namespace

TEST(SessionRecorder, InjectedDiskFullFailsWithoutThrowingAndRecoveryKeepsTheRows) {
    ScratchDir tmp("enospc");
    ByteBudget budget;
    *budget.left = 1'000'000;
    RecorderOptions opt;
    opt.write_fn = budget.writer();
    opt.reserve_bytes = 0;  // the budget is the whole disk here
    SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
    const std::string csv0 = slurp(rec.dir() / "frames.csv");
    *budget.left = 40 * 200 + 57;  // room for about 40 rows, the last one cut mid-way
    std::uint64_t s = 0;
    for (; s < 200 && !rec.failed(); ++s) rec.append(test_row(s));
    ASSERT_TRUE(rec.failed());
    EXPECT_LT(s, 200u);
    EXPECT_NE(rec.error().find("frames.csv"), std::string::npos) << rec.error();
    EXPECT_NE(rec.error().find(std::strerror(ENOSPC)), std::string::npos) << rec.error();
    for (std::uint64_t k = s; k < 300; ++k) rec.append(test_row(k));  // keeps returning, never throws
    rec.event("still alive");
    EXPECT_EQ(rec.rows_not_recorded(), 300 - rec.rows_written());
    // The cut-off row was truncated away: the file ends on a complete row.
    std::string csv = slurp(rec.dir() / "frames.csv");
    EXPECT_EQ(csv.back(), '\n');
    EXPECT_EQ(count_char(csv, '\n') - 1, rec.rows_written());
    const std::uint64_t written = rec.rows_written();
    const fs::path dir = rec.dir();

    Summary sum = rec.close();  // no space for summary or manifest
    EXPECT_FALSE(sum.files_ok);
    EXPECT_FALSE(sum.error.empty());
    EXPECT_EQ(sum.frames_captured, written);
    EXPECT_EQ(parse_yaml(slurp(dir / "manifest.yaml")).root.get("status"), "open");

    // Space back (next boot): recovery closes it with every written row.
    auto rec_list = recover_sessions(tmp.path());
    ASSERT_EQ(rec_list.size(), 1u);
    EXPECT_TRUE(rec_list[0].ok);
    EXPECT_EQ(rec_list[0].rows_kept, written);
    auto back = read_rows_file(dir / "frames.csv");
    ASSERT_EQ(back.size(), written);
    for (std::size_t i = 0; i < back.size(); ++i) EXPECT_EQ(row_text(back[i]), row_text(test_row(i)));
    EXPECT_EQ(parse_yaml(slurp(dir / "manifest.yaml")).root.get("status"), "recovered");
    EXPECT_NE(csv0.size(), 0u);
}

TEST(SessionRecorder, InjectedDiskFullWithSpaceFreedBeforeCloseClosesWithTheError) {
    ScratchDir tmp("enospc2");
    ByteBudget budget;
    *budget.left = 1'000'000;
    RecorderOptions opt;
    opt.write_fn = budget.writer();
    SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
    *budget.left = 5000;
    for (std::uint64_t s = 0; s < 100; ++s) rec.append(test_row(s));
    ASSERT_TRUE(rec.failed());
    *budget.left = 1'000'000;  // what the deleted reserve file gives back on a real disk
    Summary sum = rec.close();
    EXPECT_TRUE(sum.files_ok);
    EXPECT_NE(sum.error.find("No space left"), std::string::npos) << sum.error;
    auto mp = parse_yaml(slurp(rec.dir() / "manifest.yaml"));
    ASSERT_TRUE(mp.complete);
    EXPECT_EQ(mp.root.get("status"), "closed");
    EXPECT_NE(mp.root.get("error").find("frames.csv"), std::string::npos);
    EXPECT_EQ(std::stoull(mp.root.get("frames_not_recorded")), rec.rows_not_recorded());
    EXPECT_NE(slurp(rec.dir() / "summary.json").find("\"error\": \"" + rec.dir().string() + "/frames.csv"),
              std::string::npos);
}

TEST(SessionRecorder, FsyncErrorFailsTheRecording) {
    ScratchDir tmp("eio");
    auto fail_now = std::make_shared<bool>(false);
    RecorderOptions opt;
    opt.fsync_fn = [fail_now](int fd) {
        if (*fail_now) {
            errno = EIO;
            return -1;
        }
        return ::fsync(fd);
    };
    SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
    for (std::uint64_t s = 0; s < 10; ++s) rec.append(test_row(s));
    *fail_now = true;
    for (std::uint64_t s = 10; s < 30; ++s) rec.append(test_row(s));
    EXPECT_TRUE(rec.failed());
    EXPECT_NE(rec.error().find("fsync failed"), std::string::npos) << rec.error();
    EXPECT_FALSE(rec.last_synced_seq().has_value());
    *fail_now = false;
    EXPECT_TRUE(rec.close().files_ok);
}

namespace {

// Mounts a small tmpfs for a real ENOSPC; unmounted (lazily) at the end.
class SmallTmpfs {
  public:
    SmallTmpfs(const fs::path& where, std::size_t bytes) : path_(where) {
        fs::create_directories(where);
        std::string opts = "size=" + std::to_string(bytes);
        if (::mount("tmpfs", where.c_str(), "tmpfs", 0, opts.c_str()) == 0) {
            mounted_ = true;
        } else {
            problem_ = std::strerror(errno);
        }
    }
    ~SmallTmpfs() {
        if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
    }
    bool mounted() const { return mounted_; }
    const std::string& problem() const { return problem_; }

  private:
    fs::path path_;
    bool mounted_ = false;
    std::string problem_;
};

}  // namespace

TEST(SessionRecorder, RealFullDiskOnSmallTmpfs) {
    ScratchDir tmp("tmpfs");
    SmallTmpfs disk(tmp.path() / "mnt", 256 * 1024);
    if (!disk.mounted()) {
        // Only where mounting is refused; the injected-ENOSPC tests above cover the same code paths.
        GTEST_SKIP() << "cannot mount a 256 KiB tmpfs (" << disk.problem() << "); real ENOSPC not tested";
    }
    const fs::path root = tmp.path() / "mnt" / "SESSIONS";
    fs::create_directories(root);
    std::uint64_t free0 = free_disk_bytes(root);
    EXPECT_GT(free0, 200u * 1024);
    EXPECT_LE(free0, 256u * 1024);

    RecorderOptions too_much;
    too_much.min_free_bytes = 1u << 20;
    try {
        SessionRecorder::open_new(root, test_info(), too_much);
        ADD_FAILURE() << "a take started with too little free space";
    } catch (const SessionError& e) {
        EXPECT_NE(std::string(e.what()).find("bytes free"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(fs::is_empty(root));  // nothing left behind

    SessionRecorder rec = SessionRecorder::open_new(root, test_info());
    std::uint64_t s = 0;
    for (; s < 100'000 && !rec.failed(); ++s) {
        rec.append(test_row(s));
        if (s % 10 == 0) rec.event("progress " + std::to_string(s));
    }
    ASSERT_TRUE(rec.failed()) << "256 KiB never filled up";
    EXPECT_NE(rec.error().find(std::strerror(ENOSPC)), std::string::npos) << rec.error();
    const std::uint64_t written = rec.rows_written();
    EXPECT_GT(written, 100u);
    Summary sum = rec.close();
    EXPECT_TRUE(sum.files_ok) << sum.error;  // the reserve file made room for the final files
    EXPECT_EQ(sum.frames_captured, written);
    auto mp = parse_yaml(slurp(rec.dir() / "manifest.yaml"));
    ASSERT_TRUE(mp.complete) << mp.problem;
    EXPECT_EQ(mp.root.get("status"), "closed");
    EXPECT_NE(mp.root.get("error").find(std::strerror(ENOSPC)), std::string::npos);
    EXPECT_NE(slurp(rec.dir() / "events.log").find("recording failed: "), std::string::npos);
    auto back = read_rows_file(rec.dir() / "frames.csv");
    ASSERT_EQ(back.size(), written);
    for (std::size_t i = 0; i < back.size(); i += 37) EXPECT_EQ(row_text(back[i]), row_text(test_row(i)));
    EXPECT_TRUE(recover_sessions(root).empty());
}

namespace {

struct FakeFrameWriter : FrameWriter {
    std::vector<std::uint64_t> seqs;
    int syncs = 0, finishes = 0;
    std::uint64_t fail_at = UINT64_MAX;
    std::uint64_t checksum = 0;
    std::string begin(const fs::path& dir) override {
        spit(dir / "frames.y4m", "YUV4MPEG2 W4 H2 F30:1 Cmono\n");
        return "frames.y4m";
    }
    bool write(std::uint64_t seq, const std::uint8_t* luma, int w, int h, int stride) override {
        if (seq == fail_at) return false;
        seqs.push_back(seq);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) checksum += luma[y * stride + x];
        return true;
    }
    bool sync() override { return ++syncs > 0; }
    bool finish() override { return ++finishes > 0; }
};

}  // namespace

TEST(SessionRecorder, FrameWriterReceivesFramesSyncsAndFinishes) {
    ScratchDir tmp("fw");
    auto writer = std::make_shared<FakeFrameWriter>();
    RecorderOptions opt;
    opt.frame_writer = writer;
    std::uint8_t luma[2 * 6] = {1, 2, 3, 4, 99, 99, 5, 6, 7, 8, 99, 99};  // 4x2, stride 6
    {
        SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
        for (std::uint64_t s = 0; s < 60; ++s) {
            rec.append_luma(s, luma, 4, 2, 6);
            rec.append(test_row(s));
        }
        EXPECT_EQ(writer->syncs, 2);  // with the rows at 25 and 50
        EXPECT_EQ(rec.images_written(), 60u);
        rec.close();
        EXPECT_EQ(writer->finishes, 1);
        auto mp = parse_yaml(slurp(rec.dir() / "manifest.yaml"));
        EXPECT_EQ(mp.root.get("frames_file"), "frames.y4m");
        EXPECT_EQ(mp.root.get("images_written"), "60");
    }
    EXPECT_EQ(writer->seqs.size(), 60u);
    EXPECT_EQ(writer->checksum, 60u * 36u);  // stride padding never read

    auto failing = std::make_shared<FakeFrameWriter>();
    failing->fail_at = 5;
    opt.frame_writer = failing;
    SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info(), opt);
    for (std::uint64_t s = 0; s < 10; ++s) {
        rec.append_luma(s, luma, 4, 2, 6);
        rec.append(test_row(s));
    }
    EXPECT_TRUE(rec.failed());
    EXPECT_NE(rec.error().find("frame 5"), std::string::npos) << rec.error();
    EXPECT_EQ(rec.rows_written(), 5u);
}

TEST(SessionRecorder, BadConfigurationIsAClearErrorAndLeavesNothing) {
    ScratchDir tmp("cfg");
    auto expect_error = [&](SessionInfo info, const fs::path& root, const std::string& needle) {
        try {
            SessionRecorder::open_new(root, info);
            ADD_FAILURE() << "no error for " << needle;
        } catch (const SessionError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    SessionInfo bad_unit = test_info();
    bad_unit.unit = "unit-7";
    expect_error(bad_unit, tmp.path(), "unit name 'unit-7'");
    SessionInfo dup = test_info();
    dup.au_names.push_back("AU10");
    expect_error(dup, tmp.path(), "'AU10' appears twice");
    SessionInfo comma = test_info();
    comma.au_names.push_back("AU,1");
    expect_error(comma, tmp.path(), "AU name 'AU,1'");
    spit(tmp.path() / "plainfile", "x");
    expect_error(test_info(), tmp.path() / "plainfile" / "SESSIONS", "plainfile");
    EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 1);
}

TEST(SessionRecorder, DestructorClosesAndAuCountMismatchIsNoted) {
    ScratchDir tmp("dtor");
    fs::path dir;
    {
        SessionRecorder rec = SessionRecorder::open_new(tmp.path(), test_info());
        dir = rec.dir();
        FrameRow r = test_row(1);
        r.au.resize(2);
        rec.append(r);
        rec.append(test_row(2));
    }
    EXPECT_EQ(parse_yaml(slurp(dir / "manifest.yaml")).root.get("status"), "closed");
    EXPECT_NE(slurp(dir / "events.log").find("frame 1 has 2 AU values for 4 AU columns"), std::string::npos);
    auto back = read_rows_file(dir / "frames.csv");
    ASSERT_EQ(back.size(), 2u);
    EXPECT_EQ(back[0].au[1], test_row(1).au[1]);
    EXPECT_TRUE(std::isnan(back[0].au[2]));
}

TEST(ManifestYaml, RoundTripAndEveryPrefixIsIncompleteButSafe) {
    YamlNode m = YamlNode::new_map();
    m.set("status", YamlNode::plain("open"));
    m.set("text", YamlNode::str("tab\there \"q\" back\\slash\nnew \x01 caf\xc3\xa9 bad\xff"));
    YamlNode sub = YamlNode::new_map();
    sub.set("key with: colon", YamlNode::str("v"));
    sub.set("n", YamlNode::integer(-12));
    YamlNode deeper = YamlNode::new_map();
    deeper.set("x", YamlNode::real(0.1));
    sub.set("deeper", std::move(deeper));
    sub.set("empty", YamlNode::new_map());
    m.set("sub", std::move(sub));
    m.set("list", YamlNode::new_list({"a", "b,c", ""}));
    m.set("after", YamlNode::plain("1"));
    std::string text = facecap::session::internal::emit_yaml(m);
    auto p = parse_yaml(text);
    ASSERT_TRUE(p.complete) << p.problem << "\n" << text;
    EXPECT_EQ(p.root.get("text"), "tab\there \"q\" back\\slash\nnew \x01 caf\xc3\xa9 bad?");
    EXPECT_EQ(child(p.root, "sub").get("key with: colon"), "v");
    EXPECT_EQ(child(child(p.root, "sub"), "deeper").get("x"), "0.1");
    EXPECT_EQ(child(child(p.root, "sub"), "empty").kind, YamlNode::Kind::Map);
    EXPECT_EQ(child(p.root, "list").list, (std::vector<std::string>{"a", "b,c", ""}));
    EXPECT_EQ(p.root.get("after"), "1");
    EXPECT_EQ(facecap::session::internal::emit_yaml(p.root), text);
    for (std::size_t cut = 0; cut < text.size(); ++cut) {
        auto q = parse_yaml(std::string_view(text).substr(0, cut));
        EXPECT_FALSE(q.complete) << cut;
        EXPECT_FALSE(q.problem.empty());
    }
}

TEST(RowsFile, FilesFromBeforeTimecodesStillReadAndBadTimecodesAreDamage) {
    ScratchDir tmp("rows");
    const fs::path file = tmp.path() / "frames.csv";
    // The format before the timecode columns: the rows read, without a timecode.
    spit(file,
         "seq,stem,state,view,mono_ns,real_ns,rx,ry,rz,scale,tx,ty,AU1,residual,iterations,latency_ms\n"
         "7,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000\n");
    RowsScan scan;
    auto rows = read_rows_file(file, &scan);
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_TRUE(scan.header_ok);
    EXPECT_FALSE(scan.timecode_columns);
    EXPECT_FALSE(rows[0].has_timecode);
    EXPECT_EQ(rows[0].au, std::vector<float>{0.5f});
    // The current format: good timecodes read; out-of-range fields, a flag without a timecode, a flag of 3 or
    // a timecode without its flag are damaged lines.
    spit(file,
         "seq,stem,state,view,mono_ns,real_ns,rx,ry,rz,scale,tx,ty,AU1,residual,iterations,latency_ms,"
         "timecode,tc_flag\n"
         "1,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,23:59:59:24,0\n"
         "2,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,10:00:00;02,2\n"
         "3,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,,\n"
         "4,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,24:00:00:00,0\n"
         "5,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,,1\n"
         "6,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,10:00:00:00,3\n"
         "7,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,10:00:00:00,\n"
         "8,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,10:00:00-00,0\n");
    rows = read_rows_file(file, &scan);
    EXPECT_TRUE(scan.timecode_columns);
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_EQ(scan.lines_dropped, 5u);
    EXPECT_EQ(facecap::to_string(rows[0].timecode), "23:59:59:24");
    EXPECT_EQ(facecap::to_string(rows[1].timecode), "10:00:00;02");
    EXPECT_EQ(rows[1].tc_flag, facecap::TimecodeFlag::Skipped);
    EXPECT_FALSE(rows[2].has_timecode);
    // A damaged header: the timecode columns are learned from the first row that parses.
    spit(file, "garbage\n1,a,0,0,100,200,1,2,3,4,5,6,0.5,0.25,3,1.000000,23:59:59:24,1\n");
    rows = read_rows_file(file, &scan);
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_TRUE(scan.timecode_columns);
    EXPECT_EQ(scan.au_names, std::vector<std::string>{"au1"});
    EXPECT_EQ(rows[0].tc_flag, facecap::TimecodeFlag::Repeated);
}
