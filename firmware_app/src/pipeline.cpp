// Pipeline: the capture, tracking and recording threads of facecapd.
#include "pipeline.hpp"

#include "clock_sync.hpp"

#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "facecap/session/session_id.hpp"

namespace facecap::daemon {

namespace {

constexpr auto kPoll = std::chrono::milliseconds(100);

template <class... Ts>
struct Overloaded : Ts... {
    using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

std::string format_ms(double v) {
    if (!std::isfinite(v)) return "n/a";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

// The thread's name in /proc/PID/task/TID/comm, top -H and the journal (at most 15 characters).
void name_thread(const char* name) {
    pthread_setname_np(pthread_self(), name);
}

}  // namespace

std::uint64_t peak_resident_kib() {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line)) {
        if (line.rfind("VmHWM:", 0) == 0) {
            std::istringstream in(line.substr(6));
            std::uint64_t kib = 0;
            in >> kib;
            return kib;
        }
    }
    return 0;
}

Pipeline::Pipeline(PipelineOptions options, hal::Camera& camera, hal::Gpio& gpio, hal::Clock& clock,
                   Controller& controller, FrameProcessor& processor, ErrorMeasure* error,
                   std::vector<SenderRef> senders)
    : opt_(std::move(options)),
      camera_(camera),
      gpio_(gpio),
      clock_(clock),
      controller_(controller),
      processor_(processor),
      error_(error),
      senders_(std::move(senders)),
      frames_(opt_.frame_queue_capacity, opt_.overflow),
      records_(opt_.record_queue_capacity) {
    opt_.info.au_names = processor_.au_names();
}

Pipeline::~Pipeline() {
    stop();
}

void Pipeline::log(const std::string& line) const {
    if (opt_.log) opt_.log(line);
}

void Pipeline::start() {
    if (started_) return;
    camera_.start();
    started_ = true;
    recording_ = std::thread([this] {
        name_thread("fcd-recording");
        recording_loop();
    });
    tracking_ = std::thread([this] {
        name_thread("fcd-tracking");
        tracking_loop();
    });
    capture_ = std::thread([this] {
        name_thread("fcd-capture");
        capture_loop();
    });
}

void Pipeline::stop() {
    if (!started_ || stopped_) return;
    stopped_ = true;
    stop_capture_ = true;
    if (capture_.joinable()) capture_.join();
    frames_.close();  // tracking drains what is queued, then ends
    if (tracking_.joinable()) tracking_.join();
    records_.close();  // recording drains, closes an open take, then ends
    if (recording_.joinable()) recording_.join();
    camera_.stop();
}

downstream::StatusSnapshot Pipeline::status() const {
    return status_.read();
}

std::optional<session::Summary> Pipeline::last_summary() const {
    std::lock_guard lock(summary_mu_);
    return last_summary_;
}

// ---- capture thread ----

void Pipeline::button_event(const hal::ButtonEvent& e) {
    if (e.kind == hal::ButtonEvent::Kind::press) {
        if (e.origin.rfind("script:", 0) == 0) ++script_presses_;
        // In Idle a press means a take or, held long enough, a training take: decide at the release (or
        // when the hold time is reached). Elsewhere a press acts at once (stops a running take).
        if (opt_.long_press_ns > 0 && controller_.state() == session::SessionState::Idle) {
            press_pending_ = true;
            press_time_ = e.time_ns;
            press_origin_ = e.origin;
            return;
        }
        press_pending_ = false;
        controller_.button(e.origin);
        return;
    }
    if (!press_pending_) return;  // the release of a press already acted on
    press_pending_ = false;
    if (e.time_ns - press_time_ >= opt_.long_press_ns)
        controller_.long_press(press_origin_ + " (long press)");
    else
        controller_.button(press_origin_);
}

void Pipeline::check_long_press() {
    if (press_pending_ && clock_.monotonic_ns() - press_time_ >= opt_.long_press_ns) {
        press_pending_ = false;
        controller_.long_press(press_origin_ + " (long press)");
    }
}

void Pipeline::poll_gpio() {
    while (auto e = gpio_.poll_event()) button_event(*e);
    check_long_press();
    const hal::LedState want = led_state_for(controller_.led());
    if (want != led_shown_) {
        gpio_.set_led(want);
        led_shown_ = want;
    }
}

void Pipeline::apply_pending(Capture& c) {
    for (PendingAction& a : controller_.take_pending()) {
        if (a.kind == PendingAction::Kind::Begin) {
            c.active = true;
            c.camera_dropped = c.camera_unreadable = 0;
            c.unrecorded_base = frames_.stats().unrecorded;
            frames_.push_marker(std::move(a.begin));
        } else {
            c.active = false;
            SessionEnd end;
            end.reason = std::move(a.reason);
            end.camera_dropped = c.camera_dropped;
            end.camera_unreadable = c.camera_unreadable;
            end.unrecorded = frames_.stats().unrecorded - c.unrecorded_base;
            frames_.push_marker(std::move(end));
        }
    }
}

void Pipeline::capture_loop() {
    Capture c;
    while (!stop_capture_) {
        ++hb_capture_;
        poll_gpio();
        apply_pending(c);
        if (c.ended) {
            // A finite source is over: keep serving the button (the sim script's clock-timed presses too).
            if (auto e = gpio_.wait_event(std::chrono::nanoseconds(kPoll).count())) button_event(*e);
            check_long_press();
            continue;
        }
        hal::Frame frame;
        const hal::CaptureStatus st = camera_.next(frame, std::chrono::nanoseconds(kPoll).count());
        switch (st) {
            case hal::CaptureStatus::ok:
                capture_frame(c, frame);
                break;
            case hal::CaptureStatus::timeout:
                break;
            case hal::CaptureStatus::error:
                capture_error(c, frame);
                break;
            case hal::CaptureStatus::end_of_stream:
                c.ended = true;
                camera_ended_ = true;
                log("camera: end of stream");
                poll_gpio();  // a press scripted for the end of stream (sim board)
                apply_pending(c);
                controller_.notify();
                break;
            default:
                capture_problem(c, st);
                break;
        }
    }
    // Whatever the controller still asked for goes into the stream (the shutdown stop in particular).
    apply_pending(c);
}

void Pipeline::capture_frame(Capture& c, hal::Frame& frame) {
    const std::int64_t arrival = wall_.monotonic_ns();
    poll_gpio();  // a press scripted for this frame (sim board) applies to this frame
    apply_pending(c);
    if (!c.active) return;  // idle: frames are neither tracked nor recorded
    c.camera_dropped += frame.dropped_before;
    CapturedFrame f;
    f.seq = frame.sequence;
    f.mono_ns = frame.monotonic_ns;
    f.real_ns = frame.realtime_ns;
    f.latency_start_ns = opt_.latency_from_arrival ? arrival : frame.monotonic_ns;
    f.stem = std::move(frame.source);
    if (frame.unreadable) {
        ++c.camera_unreadable;
        f.dropped = true;
    } else if (frame.buffer) {
        // A view on a device buffer: copy it so the buffer returns to the camera now.
        f.luma = c.pool.copy(frame.luma);
        frame.release();
    } else {
        f.luma = frame.luma;  // the frame owns its image (sim, converted formats)
    }
    frames_.push_frame(std::move(f));
}

// A frame the camera could not read (the stream goes on). In a take it is counted and, when the camera
// knows its slot, recorded as lost like a frame the queue dropped: a row with state 3 and its packet.
void Pipeline::capture_error(Capture& c, hal::Frame& frame) {
    // Say so now and then, not 60 times a second.
    if (c.errors++ % 100 == 0)
        log("camera: " + camera_.last_error() + " (" + std::to_string(c.errors) + " errors so far)");
    if (frame.unreadable)
        capture_frame(c, frame);
    else if (c.active)
        ++c.camera_unreadable;
}

// A camera gone: fault once, restart every second.
void Pipeline::capture_problem(Capture& c, hal::CaptureStatus st) {
    const std::int64_t now = wall_.monotonic_ns();
    if (now < c.next_restart) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return;
    }
    if (controller_.state() != session::SessionState::Error)
        controller_.fault("camera " + std::string(hal::capture_status_name(st)) + ": " + camera_.last_error());
    c.next_restart = now + 1'000'000'000;
    camera_.stop();
    try {
        camera_.start();
        log("camera: restarted");
    } catch (const std::exception& e) {
        log(std::string("camera: restart failed: ") + e.what());
    }
}

// ---- tracking thread ----

void Pipeline::tracking_loop() {
    TrackingWorkerOptions wo;
    wo.unit_id = opt_.unit_id;
    wo.record_images = static_cast<bool>(opt_.frame_writer);
    wo.luma_in_flight = opt_.luma_in_flight;
    wo.training_luma_in_flight = opt_.training_luma_in_flight;
    wo.lossless_images = opt_.overflow == FrameQueue::Overflow::Block;
    wo.schemas = opt_.schemas;
    wo.schema = opt_.schema;
    wo.timecode_rate = opt_.timecode_rate;
    wo.timecode_offset_ns = opt_.timecode_offset_ns;
    TrackingWorker worker(wo, processor_, senders_, records_, status_, luma_in_flight_, images_skipped_);
    for (;;) {
        ++hb_tracking_;
        std::optional<PipelineItem> item = frames_.pop(kPoll);
        if (!item) {
            if (frames_.drained()) break;
            continue;
        }
        std::visit(Overloaded{
                       [&](SessionBegin& b) { worker.on_begin(b); },
                       [&](SessionEnd& e) { worker.on_end(e); },
                       [&](CapturedFrame& f) { worker.on_frame(f); },
                   },
                   *item);
    }
}

// ---- recording thread ----

void Pipeline::update_transport_counters(bool final, const std::vector<TransportTally>& end_tally) {
    if (!recorder_) return;
    const std::vector<TransportTally> now = tally(senders_);
    for (std::size_t i = 0; i < senders_.size() && i < now.size(); ++i) {
        const TransportTally b = i < take_->transports.size() ? take_->transports[i] : TransportTally{};
        std::uint64_t sent = now[i].sent - b.sent, lost = now[i].lost - b.lost;
        if (final && i < end_tally.size()) {
            // Everything this take offered is sent, decimated or (when it never went out) lost.
            const std::uint64_t offered = end_tally[i].offered - b.offered;
            sent = std::min(sent, offered);
            const std::uint64_t decimated = std::min(now[i].decimated - b.decimated, offered - sent);
            lost = offered - sent - decimated;
            recorder_->event("transport " + senders_[i].name + " (" + senders_[i].sender->name() +
                             "): offered " + std::to_string(offered) + ", sent " + std::to_string(sent) +
                             ", lost " + std::to_string(lost) + ", decimated " + std::to_string(decimated) +
                             (senders_[i].sender->stats().last_error.empty()
                                  ? std::string()
                                  : ", last error: " + senders_[i].sender->stats().last_error));
        }
        recorder_->set_transport_counters(senders_[i].name, sent, lost);
    }
}

namespace {
constexpr const char* kSchemaFile = "packet_schema.json";

// The manifest's `packet` map: the version the take's packets have, and its schema.
std::vector<std::pair<std::string, std::string>> packet_section(const downstream::PacketSchema* schema) {
    if (!schema) return {{"version", "1"}};
    char id[16];
    std::snprintf(id, sizeof id, "%08x", static_cast<unsigned>(schema->id()));
    return {{"version", "2"},
            {"schema_id", id},
            {"schema_file", kSchemaFile},
            {"bytes", std::to_string(schema->packet_size())}};
}
}  // namespace

// The take's packet schema beside its rows, so a recording of its packets (a Modbus log) decodes offline.
void Pipeline::write_schema_file(const downstream::PacketSchema& schema) {
    const std::filesystem::path file = recorder_->dir() / kSchemaFile;
    std::FILE* f = std::fopen(file.c_str(), "wb");
    const bool ok = f &&
                    std::fwrite(schema.text().data(), 1, schema.text().size(), f) == schema.text().size() &&
                    std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
    if (f) std::fclose(f);
    if (!ok) recorder_->event(file.string() + ": could not be written: " + std::strerror(errno));
}

void Pipeline::open_take(std::shared_ptr<const TakeStart> take) {
    take_ = std::move(take);
    const SessionBegin& begin = take_->marker;
    fault_reported_ = false;
    images_skipped_ = 0;
    if (error_) error_->begin_take();
    session::SessionInfo info = opt_.info;
    info.take = begin.take;
    if (!take_->au_names.empty()) info.au_names = take_->au_names;
    if (!take_->model_path.empty()) info.model = take_->model_path;
    info.model_info = take_->model_info;
    info.kind = begin.training ? "training" : "track";
    training_writer_.reset();
    recording_writer_.reset();
    info.start_mono_ns = begin.start_mono_ns;
    info.start_real_ns = begin.start_real_ns;
    if (!begin.training) info.sections.push_back({"packet", packet_section(take_->schema.get())});
    const ClockSync sync = probe_clock_sync();  // the clock as the take starts (docs/daemon.md, "Timecode")
    info.sections.push_back({"clock", clock_section(sync)});
    info.sections.back().second.emplace_back("timecode_rate", to_string(opt_.timecode_rate));
    info.sections.back().second.emplace_back("timecode_offset_ms",
                                             std::to_string(opt_.timecode_offset_ns / 1'000'000));
    info.summary_text = {{"clock_sync", sync.state}, {"clock_source", sync.source}};
    session::RecorderOptions ro = opt_.recorder;
    try {
        if (begin.training) {
            if (!opt_.training_writer) throw std::runtime_error("training takes are not available (no frame size)");
            training_writer_ = opt_.training_writer();
            ro.frame_writer = training_writer_;
        } else if (opt_.frame_writer) {
            ro.frame_writer = opt_.frame_writer();
            recording_writer_ = std::dynamic_pointer_cast<IndexedY4mWriter>(ro.frame_writer);
        }
        recorder_.emplace(session::SessionRecorder::open_new(opt_.sessions_root, info, ro));
    } catch (const std::exception& e) {
        recorder_.reset();
        log(std::string("session: cannot start the take: ") + e.what());
        controller_.fault(std::string("cannot start the take: ") + e.what());
        fault_reported_ = true;
        return;
    }
    if (take_->schema) write_schema_file(*take_->schema);
    const std::uint64_t free = recorder_->free_bytes_at_start();
    status_.write([free](downstream::StatusSnapshot& st) { st.free_disk_bytes = free; });
    recorder_->event("free disk space before the take: " + std::to_string(free) + " bytes (" +
                     std::to_string(free / (1024 * 1024)) + " MiB)");
    if (!begin.expected_id.empty() && recorder_->id() != begin.expected_id)
        recorder_->event("note: packets carry session number " + std::to_string(begin.number) +
                         " of the expected id " + begin.expected_id);
    log(std::string(begin.training ? "training take " : "session ") + recorder_->id() + " started in " +
        recorder_->dir().string() + " (scene=\"" +
        info.take.scene + "\" take=\"" + info.take.take + "\" actor=\"" + info.take.actor + "\", free disk " +
        std::to_string(free / (1024 * 1024)) + " MiB)");
}

namespace {
// A take ended by the recording thread itself (built member by member: GCC 12 at -O3 wrongly calls the
// nested braced temporary's string maybe-uninitialized).
TakeEnd ended_by(const char* reason, std::vector<TransportTally> transports) {
    TakeEnd end;
    end.marker.reason = reason;
    end.transports = std::move(transports);
    return end;
}
}  // namespace

void Pipeline::close_take(const TakeEnd& take_end) {
    const SessionEnd& end = take_end.marker;
    if (!recorder_) {
        controller_.stop_complete("");
        return;
    }
    // Give the senders up to 1.5 s to deliver the take's last packets before the counters are final.
    const std::int64_t deadline = wall_.monotonic_ns() + 1'500'000'000;
    for (;;) {
        bool idle = true;
        for (const auto& s : senders_) idle = idle && s.sender->stats().queued == 0;
        if (idle || wall_.monotonic_ns() >= deadline) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    update_transport_counters(true, take_end.transports);
    recorder_->event("stop: " + end.reason);
    if (end.camera_dropped)
        recorder_->event("camera lost " + std::to_string(end.camera_dropped) + " frames before capture");
    if (end.camera_unreadable)
        recorder_->event("camera could not read " + std::to_string(end.camera_unreadable) +
                         " frames (recorded as dropped rows)");
    if (images_skipped_)
        recorder_->event(std::to_string(images_skipped_) + " frame images not recorded (recorder behind)");
    if (recording_writer_) recording_writer_->set_skipped(images_skipped_);
    if (training_writer_) {
        training_writer_->set_skipped(images_skipped_);
        recorder_->event("training take: " + std::to_string(training_writer_->frames()) +
                         " frames in training/frames.y4m");
    }
    if (end.unrecorded)
        recorder_->event(std::to_string(end.unrecorded) + " dropped frames got no row (queue limit)");
    std::vector<std::pair<std::string, double>> extra;
    if (error_ && !take_->marker.training)
        for (auto& kv : error_->summary()) extra.push_back(kv);
    extra.emplace_back("camera_dropped", static_cast<double>(end.camera_dropped));
    extra.emplace_back("camera_unreadable", static_cast<double>(end.camera_unreadable));
    extra.emplace_back("frame_queue_capacity", static_cast<double>(opt_.frame_queue_capacity));
    if (opt_.extra_summary)
        for (auto& kv : opt_.extra_summary()) extra.push_back(kv);
    const session::Summary s = recorder_->close(extra);
    const std::string id = recorder_->id();
    const std::filesystem::path dir = recorder_->dir();
    recorder_.reset();
    std::string line = "session " + id + " closed: " + std::to_string(s.frames_captured) +
                       " frames captured, " + std::to_string(s.frames_tracked) + " tracked, " +
                       std::to_string(s.frames_lost) + " lost, " + std::to_string(s.frames_dropped) +
                       " dropped, " + format_ms(s.fps) + " fps, latency p50 " + format_ms(s.latency_ms_p50) +
                       " ms p99 " + format_ms(s.latency_ms_p99) + " ms";
    for (const auto& [name, c] : s.transports)
        line += ", " + name + " sent " + std::to_string(c.sent) + " lost " + std::to_string(c.lost);
    for (const auto& [k, v] : s.extra)
        if (k == "error_mean" || k == "error_max") line += ", " + k + " " + std::to_string(v);
    if (!s.error.empty()) line += ", error: " + s.error;
    log(line + " -> " + (dir / "summary.json").string());
    {
        std::lock_guard lock(summary_mu_);
        last_summary_ = s;
    }
    // The controller first: whoever sees the count (tests, the daemon's retention pass) finds it idle again.
    controller_.stop_complete(id);
    ++takes_closed_;
}

// The transports' counters in the open take (every second) and the free disk space (every 5 s).
void Pipeline::refresh_disk_and_counters(std::int64_t now, std::int64_t& next_counters, std::int64_t& next_disk) {
    if (recorder_ && now >= next_counters) {
        update_transport_counters(false, {});
        next_counters = now + 1'000'000'000;
    }
    if (now < next_disk) return;
    next_disk = now + 5'000'000'000LL;
    try {
        const std::uint64_t free = session::free_disk_bytes(opt_.sessions_root);
        status_.write([free](downstream::StatusSnapshot& st) { st.free_disk_bytes = free; });
    } catch (const std::exception&) {
        // The root may not exist before the first take.
    }
}

void Pipeline::record(RecordRow& r) {
    if (!r.luma.empty()) --luma_in_flight_;
    if (error_ && take_ && !take_->marker.training) error_->add(r.row.stem, r.params);
    if (!recorder_) return;
    if (!r.event.empty()) recorder_->event(r.event);
    recorder_->append(r.row);
    if (!r.luma.empty())
        recorder_->append_luma(r.row.seq, r.row.mono_ns, r.row.real_ns, r.luma.data, r.luma.cols, r.luma.rows,
                               static_cast<int>(r.luma.step));
    if (recorder_->failed() && !fault_reported_) {
        fault_reported_ = true;
        log("session " + recorder_->id() + ": recording failed: " + recorder_->error());
        controller_.fault("recording failed: " + recorder_->error());
    }
}

void Pipeline::recording_loop() {
    std::int64_t next_counters = 0, next_disk = 0;
    for (;;) {
        ++hb_recording_;
        std::optional<RecordItem> item = records_.pop(kPoll);
        refresh_disk_and_counters(wall_.monotonic_ns(), next_counters, next_disk);
        if (!item) {
            if (records_.drained()) break;
            if (recorder_) recorder_->sync_if_due(clock_.monotonic_ns());
            continue;
        }
        std::visit(Overloaded{
                       [&](std::shared_ptr<const TakeStart>& t) {
                           if (recorder_) close_take(ended_by("a new take started", t->transports));
                           open_take(std::move(t));
                       },
                       [&](TakeEnd& e) { close_take(e); },
                       [&](RecordRow& r) { record(r); },
                   },
                   *item);
    }
    if (recorder_) close_take(ended_by("facecapd stopped", tally(senders_)));
}

}  // namespace facecap::daemon
