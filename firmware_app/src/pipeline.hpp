// Pipeline: facecapd's real-time threads. capture -> (FrameQueue) -> tracking -> (BoundedQueue) -> recording,
// with one SenderThread per transport fed from the tracking thread. Session markers travel in the stream.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "controller.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/hal/gpio.hpp"
#include "facecap/session/latency.hpp"
#include "facecap/session/recorder.hpp"
#include "frame_queue.hpp"
#include "frame_writers.hpp"
#include "tracking_stage.hpp"
#include "tracking_worker.hpp"

namespace facecap::daemon {

struct PipelineOptions {
    // DropOldest for real-time sources; Block for replays (asfast sim, virtual time), which lose nothing.
    FrameQueue::Overflow overflow = FrameQueue::Overflow::DropOldest;
    std::size_t frame_queue_capacity = 4;      // frames with images waiting for the tracker
    std::size_t record_queue_capacity = 2048;  // rows waiting for the recorder (about 80 s at 25 fps)
    std::size_t luma_in_flight = 8;  // record.frames copies waiting; beyond, a frame's image is skipped
    // Latency from the frame's arrival at the capture thread instead of its timestamp (replays, whose
    // timestamps are made up).
    bool latency_from_arrival = false;
    std::filesystem::path sessions_root;
    session::SessionInfo info;          // unit, board, model, camera, au_names; take and times come per take
    session::RecorderOptions recorder;  // fsync policy, min_free_bytes, clocks (frame_writer: see below)
    std::function<std::shared_ptr<session::FrameWriter>()> frame_writer;  // one per take; empty: none
    // The writer of a training take (docs/sessions.md "Training takes"); empty: training takes refused
    // (the take starts, then faults with a clear error).
    std::function<std::shared_ptr<IndexedY4mWriter>()> training_writer;
    std::size_t training_luma_in_flight = 32;  // frame copies a training take may have waiting
    // gpio.button.long_press_ms: a press held this long in Idle starts a training take. 0: no long press.
    std::int64_t long_press_ns = 2'000'000'000;
    std::uint16_t unit_id = 0;                                            // in every packet
    // Packet version 2: the registry the senders and the Modbus server read the take's schema from, and the
    // schema's take-independent part (TrackingWorkerOptions). Null: version-1 packets.
    std::shared_ptr<downstream::SchemaRegistry> schemas;
    downstream::SchemaInfo schema;
    TimecodeRate
        timecode_rate;  // every row's and packet's SMPTE timecode (timecode.rate, timecode.offset_ms)
    std::int64_t timecode_offset_ns = 0;
    std::function<void(const std::string&)> log;                          // stderr / journal
    // More summary.json keys at close (e.g. resident memory).
    std::function<std::vector<std::pair<std::string, double>>()> extra_summary;
};

class Pipeline {
  public:
    // Everything passed by reference must outlive the pipeline. `error` may be null.
    Pipeline(PipelineOptions options, hal::Camera& camera, hal::Gpio& gpio, hal::Clock& clock,
             Controller& controller, FrameProcessor& processor, ErrorMeasure* error,
             std::vector<SenderRef> senders);
    ~Pipeline();
    Pipeline(const Pipeline&) = delete;
    Pipeline& operator=(const Pipeline&) = delete;

    // Starts the camera and the three threads. Throws hal::CameraError when the camera cannot start.
    void start();
    // Ends capture at once; tracking and recording finish what is queued. A take still open (no stop came
    // through) is closed by the recording thread. Idempotent.
    void stop();

    bool camera_ended() const { return camera_ended_; }               // a finite source reached its end
    std::uint64_t script_presses() const { return script_presses_; }  // presses from the sim GPIO script
    downstream::StatusSnapshot status() const;
    // The summary of the last closed take, and how many takes were closed.
    std::optional<session::Summary> last_summary() const;
    std::uint64_t takes_closed() const { return takes_closed_; }
    // Loop counters of the three threads (the watchdog is fed only while all of them move).
    std::array<std::uint64_t, 3> heartbeats() const { return {hb_capture_, hb_tracking_, hb_recording_}; }
    FrameQueue::Stats frame_queue_stats() const { return frames_.stats(); }

  private:
    // The capture thread's state between frames.
    struct Capture {
        bool active = false;  // a take is open: frames go to the queue
        std::uint64_t camera_dropped = 0, unrecorded_base = 0;
        std::uint64_t camera_unreadable = 0;  // frames of this take the camera could not read
        std::uint64_t errors = 0;
        bool ended = false;  // a finite source reached its end
        std::int64_t next_restart = 0;
        LumaPool pool;
    };
    void capture_loop();
    void capture_frame(Capture& c, hal::Frame& frame);
    void capture_error(Capture& c, hal::Frame& frame);
    void capture_problem(Capture& c, hal::CaptureStatus st);
    void tracking_loop();
    void recording_loop();
    void poll_gpio();
    void button_event(const hal::ButtonEvent& e);
    void check_long_press();
    void apply_pending(Capture& c);
    void log(const std::string& line) const;

    // Recording thread helpers.
    void record(RecordRow& r);
    void refresh_disk_and_counters(std::int64_t now, std::int64_t& next_counters, std::int64_t& next_disk);
    void open_take(std::shared_ptr<const TakeStart> take);
    void write_schema_file(const downstream::PacketSchema& schema);
    void close_take(const TakeEnd& end);
    void update_transport_counters(bool final, const std::vector<TransportTally>& end_tally);

    PipelineOptions opt_;
    hal::Camera& camera_;
    hal::Gpio& gpio_;
    hal::Clock& clock_;
    Controller& controller_;
    FrameProcessor& processor_;
    ErrorMeasure* error_;
    std::vector<SenderRef> senders_;

    FrameQueue frames_;
    BoundedQueue<RecordItem> records_;
    std::atomic<bool> stop_capture_{false};
    std::atomic<bool> camera_ended_{false};
    std::atomic<std::uint64_t> script_presses_{0};
    std::atomic<std::uint64_t> hb_capture_{0}, hb_tracking_{0}, hb_recording_{0};
    std::atomic<std::size_t> luma_in_flight_{0};
    std::atomic<std::uint64_t> takes_closed_{0};
    std::thread capture_, tracking_, recording_;
    bool started_ = false, stopped_ = false;
    hal::LedState led_shown_ = hal::LedState::off;
    // Capture thread: a press in Idle waits for its release (a take) or for long_press_ns (a training take).
    bool press_pending_ = false;
    std::int64_t press_time_ = 0;
    std::string press_origin_;

    hal::SystemClock wall_;  // real time (latency, timeouts), whatever clock the devices run on
    StatusBoard status_;
    mutable std::mutex summary_mu_;
    std::optional<session::Summary> last_summary_;

    // Recording thread state.
    std::optional<session::SessionRecorder> recorder_;
    std::shared_ptr<const TakeStart> take_;  // of the open take
    std::shared_ptr<IndexedY4mWriter> training_writer_;
    std::shared_ptr<IndexedY4mWriter> recording_writer_;  // record.frames: y4m (its frames_skipped at close)
    bool fault_reported_ = false;
    std::atomic<std::uint64_t> images_skipped_{0};
};

// VmHWM (peak resident memory) of this process in KiB from /proc/self/status; 0 if unknown.
std::uint64_t peak_resident_kib();

}  // namespace facecap::daemon
