// facecapd's pipeline with a sim camera on virtual time and a stand-in tracker: rows for every frame,
// dropped rows when tracking falls behind, nothing dropped in replay mode, packets per frame, luma writers.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <filesystem>
#include <fstream>
#include <thread>

#include "child_process.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/hal/sim_timeline.hpp"
#include "facecap/session/rows_file.hpp"
#include "frame_writers.hpp"
#include "pipeline.hpp"
#include "test_data.hpp"

using namespace facecap;
using namespace facecap::daemon;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

// Stands in for the tracker: parameters from the frame's pixel value, an optional real-time delay.
class FakeProcessor final : public FrameProcessor {
  public:
    explicit FakeProcessor(std::chrono::milliseconds delay) : delay_(delay) {}
    std::vector<std::string> au_names() const override { return {"AU1", "AU2"}; }
    void begin_take() override { ++takes; }
    void track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
               downstream::ParamPacket& packet) override {
        std::this_thread::sleep_for(delay_);
        const double v = luma.at<std::uint8_t>(0, 0);
        row.state = session::FrameState::Tracking;
        row.rx = v;
        row.scale = 100;
        row.au = {static_cast<float>(v / 10), 0.5f};
        row.iterations = 3;
        params = {v, 0, 0, 100, 0, 0, v / 10, 0.5};
        packet.state = downstream::FrameState::Tracking;
        packet.rx = static_cast<float>(v);
        last_ = static_cast<float>(v);
    }
    void fill_dropped(downstream::ParamPacket& packet) override {
        packet.state = downstream::FrameState::Dropped;
        packet.rx = last_;
    }
    int takes = 0;

  private:
    std::chrono::milliseconds delay_;
    float last_ = 0;
};

// Counts what reaches the recording thread's error measure.
class CountingMeasure final : public ErrorMeasure {
  public:
    void begin_take() override { fitted = missing = 0; }
    void add(const std::string&, const std::vector<double>& params) override {
        ++(params.empty() ? missing : fitted);
    }
    std::vector<std::pair<std::string, double>> summary() const override {
        return {{"test_fitted", static_cast<double>(fitted)}, {"test_missing", static_cast<double>(missing)}};
    }
    int fitted = 0, missing = 0;
};

class RecordingTransport final : public downstream::Transport {
  public:
    explicit RecordingTransport(std::shared_ptr<std::vector<downstream::ParamPacket>> out,
                                std::shared_ptr<const downstream::SchemaRegistry> schemas = nullptr)
        : out_(std::move(out)), schemas_(std::move(schemas)) {}
    std::string name() const override { return "memory"; }
    bool connect() override { return true; }
    void disconnect() override {}
    bool connected() const override { return true; }
    bool send(const std::vector<std::uint8_t>& bytes) override {
        std::optional<downstream::ParamPacket> p;
        if (const auto pre = downstream::read_v2_preamble(bytes); pre && schemas_) {
            if (const auto schema = schemas_->find(pre->schema_id)) p = downstream::decode_v2(bytes, *schema);
        } else {
            p = downstream::decode(bytes);
        }
        if (!p) return false;
        std::lock_guard lock(mu_);
        out_->push_back(*p);
        return true;
    }
    std::string last_error() const override { return {}; }

  private:
    std::mutex mu_;
    std::shared_ptr<std::vector<downstream::ParamPacket>> out_;
    std::shared_ptr<const downstream::SchemaRegistry> schemas_;
};

struct PipelineRun {
    session::Summary summary;
    std::vector<session::FrameRow> rows;
    fs::path dir;
    std::vector<downstream::ParamPacket> packets;
    int fitted = 0, missing = 0;
};

// Frames 0..n-1 as 32x24 PGM files whose pixels hold the frame number.
void write_frames(const fs::path& dir, int n) {
    fs::create_directories(dir);
    for (int i = 0; i < n; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05d.pgm", i);
        hal::write_pgm(dir / name, cv::Mat(24, 32, CV_8UC1, cv::Scalar(i)));
    }
}

// The sim board of these tests: frames 0..n-1 (write_frames) from a sim camera paced by a virtual clock at
// 25 fps, and the sim GPIO running `script` on the same clock.
// `corrupt` frames are cut-off PGM files the sim camera cannot read.
struct SimRig {
    SimRig(const test::TempDir& tmp, int frames, const std::string& script,
           const std::vector<int>& corrupt = {}, double fps = 25)
        : clock(1'000'000'000, 1'717'236'000'000'000'000LL, true) {
        write_frames(fs::path(tmp.path()) / "frames", frames);
        for (int i : corrupt) {
            char name[32];
            std::snprintf(name, sizeof name, "frame_%05d.pgm", i);
            std::ofstream(fs::path(tmp.path()) / "frames" / name, std::ios::binary) << "P5\n32 24\n255\nxx";
        }
        hal::CameraOptions co;
        co.device = (fs::path(tmp.path()) / "frames").string();
        co.clock = &clock;
        co.pacing = hal::SimPacing::clock;
        hal::GpioOptions go;
        go.clock = &clock;
        go.sim_script = script;
        go.sim_timeline = std::make_shared<hal::SimTimeline>();  // the sim board's link, as board::make_devices
        camera = hal::announce_frames(hal::create_camera("sim", co), go.sim_timeline);
        hal::CameraConfig cc;
        cc.fps = fps;
        cc.buffer_count = 4;
        camera->configure(cc);
        gpio = hal::make_sim_gpio(go);
    }
    hal::VirtualClock clock;
    std::unique_ptr<hal::Camera> camera;
    std::unique_ptr<hal::SimGpio> gpio;
};

PipelineRun run_pipeline(const test::TempDir& tmp, int frames, FrameQueue::Overflow overflow,
                         std::chrono::milliseconds delay, const std::string& record = "none",
                         const std::vector<int>& corrupt = {},
                         const std::string& script = "start@frame:0, stop@end", double fps = 25,
                         std::shared_ptr<downstream::SchemaRegistry> schemas = nullptr) {
    SimRig rig(tmp, frames, script, corrupt, fps);
    auto& clock = rig.clock;
    auto& camera = rig.camera;
    auto& gpio = rig.gpio;

    ControllerOptions ko;
    ko.sessions_root = fs::path(tmp.path()) / "sessions";
    ko.unit = "test";
    ko.clock = &clock;
    Controller controller(ko);

    auto packets = std::make_shared<std::vector<downstream::ParamPacket>>();
    downstream::SenderConfig sc;
    sc.queue_capacity = 4096;
    downstream::SenderThread sender(std::make_unique<RecordingTransport>(packets, schemas), sc);

    PipelineOptions po;
    po.overflow = overflow;
    po.frame_queue_capacity = 2;
    po.sessions_root = ko.sessions_root;
    po.info.unit = "test";
    po.info.board = "test";
    po.recorder.mono_clock = [&clock] { return clock.monotonic_ns(); };
    po.recorder.real_clock = [&clock] { return clock.realtime_ns(); };
    if (record != "none") po.frame_writer = [record] { return make_frame_writer(record, 32, 24, 25); };
    po.unit_id = 9;
    po.schemas = schemas;
    po.timecode_rate = *facecap::parse_timecode_rate("25");
    po.schema.timecode_rate = "25";
    FakeProcessor processor(delay);
    CountingMeasure measure;
    Pipeline pipeline(po, *camera, *gpio, clock, controller, processor, &measure, {{"memory", &sender}});
    pipeline.start();
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (pipeline.takes_closed() == 0 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(5ms);
    EXPECT_EQ(pipeline.takes_closed(), 1u);
    EXPECT_EQ(controller.state(), session::SessionState::Idle);
    EXPECT_TRUE(pipeline.camera_ended());
    EXPECT_EQ(pipeline.script_presses(), 2u);
    // The capture thread shows the state on the LED within its 100 ms loop.
    const auto led_deadline = std::chrono::steady_clock::now() + 5s;
    while (gpio->led() != hal::LedState::idle && std::chrono::steady_clock::now() < led_deadline)
        std::this_thread::sleep_for(5ms);
    EXPECT_EQ(gpio->led(), hal::LedState::idle);
    pipeline.stop();
    sender.stop();

    PipelineRun r;
    auto s = pipeline.last_summary();
    EXPECT_TRUE(s.has_value());
    if (s) r.summary = *s;
    r.dir = ko.sessions_root / r.summary.session_id;
    r.rows = session::read_rows_file(r.dir / "frames.csv");
    r.packets = *packets;
    r.fitted = measure.fitted;
    r.missing = measure.missing;
    EXPECT_EQ(processor.takes, 1);
    return r;
}

double extra(const session::Summary& s, const std::string& key) {
    for (const auto& [k, v] : s.extra)
        if (k == key) return v;
    ADD_FAILURE() << "no " << key << " in the summary";
    return -1;
}

}  // namespace

TEST(FacecapdPipeline, SlowTrackerDropsFramesButEveryFrameGetsARow) {
    test::TempDir tmp;
    constexpr int kFrames = 40;
    // Virtual time lets the sim camera run far ahead of a tracker that needs 4 ms of real time per frame.
    const PipelineRun r = run_pipeline(tmp, kFrames, FrameQueue::Overflow::DropOldest, 4ms);
    EXPECT_EQ(r.summary.status, "closed");
    EXPECT_EQ(r.summary.frames_captured, static_cast<std::uint64_t>(kFrames));
    EXPECT_GT(r.summary.frames_dropped, 0u);
    EXPECT_EQ(r.summary.frames_tracked + r.summary.frames_dropped, static_cast<std::uint64_t>(kFrames));
    ASSERT_EQ(r.rows.size(), static_cast<std::size_t>(kFrames));
    std::uint64_t dropped_rows = 0;
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
        const auto& row = r.rows[i];
        EXPECT_EQ(row.seq, i);
        EXPECT_EQ(row.mono_ns, 1'000'000'000 + static_cast<std::int64_t>(i) * 40'000'000);
        if (row.state == session::FrameState::Dropped) {
            ++dropped_rows;
            EXPECT_EQ(row.done_ns, 0);  // dropped rows are no latency samples
        } else {
            EXPECT_EQ(row.rx, static_cast<double>(i));  // the processor saw this frame's image
            EXPECT_GT(row.done_ns, 0);
        }
    }
    EXPECT_EQ(dropped_rows, r.summary.frames_dropped);
    EXPECT_EQ(r.summary.latency_samples, r.summary.frames_tracked);
    // One packet per frame, dropped ones included, in order, with the take's number.
    ASSERT_EQ(r.packets.size(), static_cast<std::size_t>(kFrames));
    for (std::size_t i = 0; i < r.packets.size(); ++i) {
        EXPECT_EQ(r.packets[i].frame_seq, i);
        EXPECT_EQ(r.packets[i].unit_id, 9);
        EXPECT_EQ(r.packets[i].session_id, 1u);
        EXPECT_EQ(r.packets[i].state == downstream::FrameState::Dropped, r.rows[i].state == session::FrameState::Dropped);
    }
    ASSERT_EQ(r.summary.transports.count("memory"), 1u);
    EXPECT_EQ(r.summary.transports.at("memory").sent, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(r.summary.transports.at("memory").lost, 0u);
    EXPECT_EQ(r.fitted, static_cast<int>(r.summary.frames_tracked));
    EXPECT_EQ(r.missing, static_cast<int>(r.summary.frames_dropped));
    EXPECT_EQ(extra(r.summary, "test_missing"), static_cast<double>(r.summary.frames_dropped));
    EXPECT_EQ(extra(r.summary, "frame_queue_capacity"), 2.0);
}

TEST(FacecapdPipeline, ReplayModeDropsNothing) {
    test::TempDir tmp;
    constexpr int kFrames = 30;
    const PipelineRun r = run_pipeline(tmp, kFrames, FrameQueue::Overflow::Block, 2ms);
    EXPECT_EQ(r.summary.frames_captured, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(r.summary.frames_tracked, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(r.summary.frames_dropped, 0u);
    EXPECT_DOUBLE_EQ(r.summary.fps, 25.0);  // virtual timestamps at the configured rate
    for (std::size_t i = 0; i < r.rows.size(); ++i) EXPECT_EQ(r.rows[i].rx, static_cast<double>(i));
    const std::string events = test::read_file(r.dir / "events.log");
    EXPECT_NE(events.find("free disk space before the take"), std::string::npos);
    EXPECT_NE(events.find("stop: button_press from script:stop"), std::string::npos);
}

// Issue 22 defect 5: a frame the sim camera cannot read is not lost silently: it has its row (state 3,
// dropped) at its time and its packet, the summary counts it and the events name the count.
TEST(FacecapdPipeline, UnreadableFramesGetARowAPacketAndACount) {
    test::TempDir tmp;
    constexpr int kFrames = 30;
    const std::vector<int> corrupt = {1, 7, 13};
    const PipelineRun r = run_pipeline(tmp, kFrames, FrameQueue::Overflow::Block, 1ms, "none", corrupt);
    EXPECT_EQ(r.summary.frames_captured, static_cast<std::uint64_t>(kFrames));
    ASSERT_EQ(r.rows.size(), static_cast<std::size_t>(kFrames));
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
        EXPECT_EQ(r.rows[i].seq, i);
        EXPECT_EQ(r.rows[i].mono_ns, 1'000'000'000 + static_cast<std::int64_t>(i) * 40'000'000);
        char stem[32];
        std::snprintf(stem, sizeof stem, "frame_%05zu", i);
        EXPECT_EQ(r.rows[i].stem, stem);
        if (std::find(corrupt.begin(), corrupt.end(), static_cast<int>(i)) != corrupt.end()) {
            EXPECT_EQ(r.rows[i].state, session::FrameState::Dropped) << i;
        } else {
            EXPECT_EQ(r.rows[i].state, session::FrameState::Tracking) << i;
            EXPECT_EQ(r.rows[i].rx, static_cast<double>(i));
        }
    }
    EXPECT_EQ(r.summary.frames_dropped, corrupt.size());
    EXPECT_EQ(r.summary.frames_tracked, kFrames - corrupt.size());
    EXPECT_EQ(extra(r.summary, "camera_unreadable"), static_cast<double>(corrupt.size()));
    EXPECT_EQ(extra(r.summary, "camera_dropped"), 0.0);
    ASSERT_EQ(r.packets.size(), static_cast<std::size_t>(kFrames));
    for (int i : corrupt)
        EXPECT_EQ(r.packets[static_cast<std::size_t>(i)].state, downstream::FrameState::Dropped);
    EXPECT_EQ(r.missing, static_cast<int>(corrupt.size()));
    const std::string events = test::read_file(r.dir / "events.log");
    EXPECT_NE(events.find("camera could not read 3 frames"), std::string::npos) << events;
}

// An unreadable frame counts for the sim script: a start at it starts the take there (its row the
// first, dropped), a stop at it stops there (no row).
TEST(FacecapdPipeline, UnreadableFramesCountForTheSimScript) {
    test::TempDir tmp;
    const PipelineRun r = run_pipeline(tmp, 15, FrameQueue::Overflow::Block, 1ms, "none", {3, 9},
                                       "start@frame:3, stop@frame:9");
    ASSERT_EQ(r.rows.size(), 6u);
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
        EXPECT_EQ(r.rows[i].seq, i + 3);
        EXPECT_EQ(r.rows[i].state, i == 0 ? session::FrameState::Dropped : session::FrameState::Tracking) << i;
    }
    EXPECT_EQ(extra(r.summary, "camera_unreadable"), 1.0);
}

TEST(FacecapdPipeline, RecordsLumaFramesAsY4m) {
    test::TempDir tmp;
    const PipelineRun r = run_pipeline(tmp, 5, FrameQueue::Overflow::Block, 0ms, "y4m");
    hal::Y4mReader reader(r.dir / "frames.y4m");
    cv::Mat m;
    int n = 0;
    while (reader.read(m)) {
        EXPECT_EQ(m.at<std::uint8_t>(3, 7), n);
        ++n;
    }
    EXPECT_EQ(n, 5);
    EXPECT_NE(test::read_file(r.dir / "manifest.yaml").find("frames_file: \"frames.y4m\""),
              std::string::npos);
}

TEST(FacecapdPipeline, RecordsLumaFramesAsJpeg) {
    test::TempDir tmp;
    const PipelineRun r = run_pipeline(tmp, 3, FrameQueue::Overflow::Block, 0ms, "jpeg");
    for (int i = 0; i < 3; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%08d.jpg", i);
        const cv::Mat m = hal::read_luma(r.dir / "frames" / name);
        EXPECT_EQ(m.cols, 32);
        EXPECT_NEAR(m.at<std::uint8_t>(10, 10), i, 2);  // lossy, flat image
    }
}

TEST(FacecapdFrameWriters, UnknownKindIsRefused) {
    EXPECT_EQ(make_frame_writer("none", 8, 8, 25), nullptr);
    EXPECT_THROW(make_frame_writer("png", 8, 8, 25), std::invalid_argument);
}

namespace {

struct TrainingRun {
    session::Summary summary;
    std::vector<session::FrameRow> rows;
    fs::path dir;
    std::size_t packets = 0;
    int processor_takes = 0;
    session::SessionState end_state = session::SessionState::Idle;
    std::string error;
};

// The pipeline on synthetic frames with the sim GPIO running `script`; a training take's writer whose free
// space seam is `free_bytes` (guard: 64 MiB).
TrainingRun run_training(const test::TempDir& tmp, int frames, const std::string& script,
                         std::function<std::uint64_t(const fs::path&)> free_bytes = {}) {
    SimRig rig(tmp, frames, script);
    auto& clock = rig.clock;
    auto& camera = rig.camera;
    auto& gpio = rig.gpio;
    ControllerOptions ko;
    ko.sessions_root = fs::path(tmp.path()) / "sessions";
    ko.unit = "test";
    ko.clock = &clock;
    Controller controller(ko);
    auto packets = std::make_shared<std::vector<downstream::ParamPacket>>();
    downstream::SenderThread sender(std::make_unique<RecordingTransport>(packets));
    PipelineOptions po;
    po.overflow = FrameQueue::Overflow::Block;
    po.sessions_root = ko.sessions_root;
    po.info.unit = "test";
    po.info.board = "test";
    po.recorder.mono_clock = [&clock] { return clock.monotonic_ns(); };
    po.recorder.real_clock = [&clock] { return clock.realtime_ns(); };
    po.long_press_ns = 1'000'000'000;
    po.training_writer = [root = ko.sessions_root, free_bytes] {
        IndexedY4mWriter::Options o;
        o.width = 32;
        o.height = 24;
        o.fps = 25;
        o.guard_root = root;
        o.min_free_bytes = 64ull << 20;
        o.free_bytes = free_bytes;
        return std::make_shared<IndexedY4mWriter>(o);
    };
    FakeProcessor processor(0ms);
    Pipeline pipeline(po, *camera, *gpio, clock, controller, processor, nullptr, {{"memory", &sender}});
    pipeline.start();
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while ((pipeline.takes_closed() == 0 || controller.session_open() || !pipeline.camera_ended()) &&
           std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(5ms);
    pipeline.stop();
    sender.stop();
    TrainingRun r;
    r.end_state = controller.state();
    r.error = controller.last_error();
    if (auto s = pipeline.last_summary()) r.summary = *s;
    r.dir = ko.sessions_root / r.summary.session_id;
    r.rows = session::read_rows_file(r.dir / "frames.csv");
    r.packets = packets->size();
    r.processor_takes = processor.takes;
    return r;
}

// Every frame of training/frames.y4m equals the sim camera's source frame of its index line.
void expect_training_frames_match(const TrainingRun& r, const fs::path& frames_dir, std::size_t expected) {
    const auto csv = test::read_file(r.dir / "training/frames.csv");
    std::vector<std::string> lines;
    for (std::size_t p = 0, q; (q = csv.find('\n', p)) != std::string::npos; p = q + 1)
        lines.push_back(csv.substr(p, q - p));
    ASSERT_EQ(lines.size(), expected + 1);
    EXPECT_EQ(lines[0], "index,sequence,monotonic_ns,realtime_ns");
    hal::Y4mReader reader(r.dir / "training/frames.y4m");
    EXPECT_EQ(reader.header().width, 32);
    cv::Mat m;
    std::size_t n = 0;
    while (reader.read(m)) {
        ASSERT_LT(n + 1, lines.size());
        unsigned long long index = 0, seq = 0;
        long long mono = 0, real = 0;
        ASSERT_EQ(std::sscanf(lines[n + 1].c_str(), "%llu,%llu,%lld,%lld", &index, &seq, &mono, &real), 4);
        EXPECT_EQ(index, n);
        // The row of that sequence number names the source frame; the luma must be exactly its pixels.
        const auto row = std::find_if(r.rows.begin(), r.rows.end(), [&](const auto& x) { return x.seq == seq; });
        ASSERT_NE(row, r.rows.end()) << seq;
        EXPECT_EQ(row->mono_ns, mono);
        EXPECT_EQ(row->real_ns, real);
        const cv::Mat source = hal::read_luma(frames_dir / (row->stem + ".pgm"));
        EXPECT_EQ(cv::norm(source, m, cv::NORM_INF), 0.0) << row->stem;
        ++n;
    }
    EXPECT_EQ(n, expected);
}

}  // namespace

TEST(FacecapdTraining, LongPressInTheSimTimelineRecordsATrainingTake) {
    test::TempDir tmp;
    // Held 1.5 s from frame 0 (long press = 1 s): the training take starts once the hold time is reached,
    // i.e. at the frame of t = 1 s (frame 25 at 25 fps); the press at frame 40 stops it.
    const TrainingRun r = run_training(tmp, 50, "train@frame:0+1.5s, stop@frame:40");
    ASSERT_FALSE(r.summary.session_id.empty());
    EXPECT_EQ(r.end_state, session::SessionState::Idle) << r.error;
    ASSERT_FALSE(r.rows.empty());
    EXPECT_EQ(r.rows.front().stem, "frame_00025");
    EXPECT_EQ(r.rows.back().stem, "frame_00039");
    for (const auto& row : r.rows) EXPECT_EQ(row.state, session::FrameState::NotTracked);
    EXPECT_EQ(r.summary.frames_not_tracked, 15u);
    EXPECT_EQ(r.summary.frames_tracked, 0u);
    EXPECT_EQ(r.packets, 0u) << "a training take sends nothing downstream";
    EXPECT_EQ(r.processor_takes, 0) << "a training take does not track";
    expect_training_frames_match(r, fs::path(tmp.path()) / "frames", 15);
    const std::string m = test::read_file(r.dir / "manifest.yaml");
    EXPECT_NE(m.find("kind: training"), std::string::npos) << m;
    EXPECT_NE(m.find("frames_file: \"training/frames.y4m\""), std::string::npos) << m;
    EXPECT_NE(m.find("index_file: \"training/frames.csv\""), std::string::npos) << m;
    EXPECT_NE(m.find("  frames: 15\n"), std::string::npos) << m;
    EXPECT_NE(m.find("frames_skipped: 0"), std::string::npos) << m;
    EXPECT_NE(m.find("status: closed"), std::string::npos) << m;
}

TEST(FacecapdTraining, ShortPressStillStartsATrackingTake) {
    test::TempDir tmp;
    // Released after 0.5 s (< 1 s): a tracking take from the release (frame 13 at t = 0.52 s).
    const TrainingRun r = run_training(tmp, 30, "go@frame:0+500ms, stop@frame:20");
    ASSERT_FALSE(r.rows.empty());
    EXPECT_EQ(r.rows.front().stem, "frame_00013");
    EXPECT_EQ(r.rows.front().state, session::FrameState::Tracking);
    EXPECT_EQ(r.processor_takes, 1);
    EXPECT_GT(r.packets, 0u);
    EXPECT_FALSE(fs::exists(r.dir / "training"));
    EXPECT_NE(test::read_file(r.dir / "manifest.yaml").find("kind: track"), std::string::npos);
}

TEST(FacecapdTraining, DiskGuardStopsATrainingTakeWithAClearErrorAndKeepsTheFrames) {
    test::TempDir tmp;
    // 100 MiB free for the first second of capture, then 40 MiB: below the 64 MiB guard.
    std::atomic<int> calls{0};
    const TrainingRun r = run_training(tmp, 60, "train@frame:0+1s", [&calls](const fs::path&) {
        return (calls++ == 0 ? 100ull : 40ull) << 20;
    });
    EXPECT_EQ(r.end_state, session::SessionState::Error);
    EXPECT_NE(r.error.find("free space 40 MiB below sessions.min_free_mib 64"), std::string::npos) << r.error;
    EXPECT_NE(r.summary.error.find("training/frames.y4m: stopped"), std::string::npos) << r.summary.error;
    const std::string m = test::read_file(r.dir / "manifest.yaml");
    EXPECT_NE(m.find("status: closed"), std::string::npos) << m;
    // The frames of the first second are complete and readable (25 of them).
    expect_training_frames_match(r, fs::path(tmp.path()) / "frames", 25);
}

// Timecode (issue 20 item 4): every row and packet of a take at the nominal rate advances by one label per
// frame, unflagged; a camera 0.1 % fast (25.025 fps against timecode 25) repeats a label about once every
// 1000 frames, and each repeat is flagged in its row and packet and counted in the summary.
TEST(FacecapdPipeline, TimecodeAdvancesOncePerFrameAndACameraRunningFastIsFlagged) {
    for (const double fps : {25.0, 25.025}) {
        SCOPED_TRACE("camera at " + std::to_string(fps) + " fps");
        test::TempDir tmp;
        constexpr int kFrames = 2500;
        auto schemas = std::make_shared<downstream::SchemaRegistry>();
        const PipelineRun r = run_pipeline(tmp, kFrames, FrameQueue::Overflow::Block, 0ms, "none", {},
                                           "start@frame:0, stop@end", fps, schemas);
        ASSERT_EQ(r.rows.size(), static_cast<std::size_t>(kFrames));
        ASSERT_EQ(r.packets.size(), static_cast<std::size_t>(kFrames));
        const facecap::TimecodeRate rate = *facecap::parse_timecode_rate("25");
        std::uint64_t repeated = 0;
        for (std::size_t i = 0; i < r.rows.size(); ++i) {
            const auto& row = r.rows[i];
            ASSERT_TRUE(row.has_timecode) << i;
            const std::uint32_t label = *facecap::timecode_label(row.timecode, rate);
            EXPECT_EQ(r.packets[i].tc_label, label) << i;
            EXPECT_EQ(r.packets[i].tc_flag, static_cast<std::uint8_t>(row.tc_flag)) << i;
            EXPECT_EQ(r.packets[i].tc_frames, row.timecode.frames) << i;
            EXPECT_NE(row.tc_flag, facecap::TimecodeFlag::Skipped) << i;
            if (i == 0) continue;
            const std::uint32_t prev = *facecap::timecode_label(r.rows[i - 1].timecode, rate);
            if (row.tc_flag == facecap::TimecodeFlag::Repeated) {
                ++repeated;
                EXPECT_EQ(label, prev) << i;
            } else {
                EXPECT_EQ(label, prev + 1) << i;  // the virtual clock starts far from midnight
            }
        }
        EXPECT_EQ(r.summary.timecode_repeated, repeated);
        EXPECT_EQ(r.summary.timecode_skipped, 0u);
        if (fps == 25.0) {
            EXPECT_EQ(repeated, 0u);
        } else {  // 2500 frames 0.1 % fast: 2.5 periods of drift, a repeat after each whole one
            EXPECT_GE(repeated, 2u);
            EXPECT_LE(repeated, 3u);
        }
    }
}
