// The tracking thread's work, per stream item: on_begin / on_frame / on_end. It tracks each frame of a
// tracking take (or passes a training take's frames on untracked), sends the packet to every transport,
// hands the row to the recording thread and keeps the take's statistics for the status registers.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/schema.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/session/latency.hpp"
#include "facecap/timecode.hpp"
#include "frame_queue.hpp"
#include "pipeline_types.hpp"
#include "tracking_stage.hpp"

namespace facecap::daemon {

struct SenderRef {
    std::string name;  // summary.json key: modbus_tcp, modbus_rtu, udp
    downstream::SenderThread* sender = nullptr;
};

// Every sender's cumulative counters, in the order of `senders`.
std::vector<TransportTally> tally(const std::vector<SenderRef>& senders);

// The status registers' snapshot: written by the pipeline's threads, read by the main loop and commands.
class StatusBoard {
  public:
    downstream::StatusSnapshot read() const {
        std::lock_guard lock(mu_);
        return s_;
    }
    template <typename F>
    void write(F&& f) {
        std::lock_guard lock(mu_);
        f(s_);
    }

  private:
    mutable std::mutex mu_;
    downstream::StatusSnapshot s_;
};

// The running take's counters; publish() is the one place that writes them to the status registers.
class TakeStatistics {
  public:
    void begin(const TakeStart& take, StatusBoard& board);
    // A frame of the take (any state), with its latency when it was tracked (not dropped).
    void add(const session::FrameRow& row, std::optional<std::int64_t> latency_ns);
    // Writes the counters; the latency quantiles (a histogram scan) at most once a second, and at the end.
    void publish(StatusBoard& board, std::int64_t now_ns);
    void publish_end(StatusBoard& board) const;

  private:
    bool training_ = false;
    session::LatencyStats latency_;
    std::uint64_t tracked_ = 0, dropped_ = 0, frames_ = 0;
    std::int64_t first_mono_ = 0, last_mono_ = 0, next_quantiles_ = 0;
    FrameState state_ = FrameState::Lost;
    std::optional<float> residual_;  // of the latest tracked frame
};

struct TrackingWorkerOptions {
    std::uint16_t unit_id = 0;              // in every packet
    bool record_images = false;             // record.frames: tracked frames' images go to the recorder
    std::size_t luma_in_flight = 8;         // image copies waiting for the recorder, tracking takes
    std::size_t training_luma_in_flight = 32;  // the same, training takes
    // Replays (virtual time, asfast sim: the lossless frame queue): wait for the recorder instead of skipping
    // an image, so a recorded take holds every tracked frame (what `facecap replay` needs).
    bool lossless_images = false;
    // Packet version 2 (downstream.packet_version): each tracking take's schema is `schema` with the take's
    // AUs and model, published here before its first packet. Null: version-1 packets.
    std::shared_ptr<downstream::SchemaRegistry> schemas;
    downstream::SchemaInfo schema;
    // Every frame's SMPTE timecode (rows and packets), from its realtime capture stamp.
    TimecodeRate timecode_rate;
    std::int64_t timecode_offset_ns = 0;
};

class TrackingWorker {
  public:
    // Everything passed by reference must outlive the worker. `luma_in_flight` is decremented by the
    // recording thread as it writes an image; `images_skipped` counts images left out (recorder behind).
    TrackingWorker(TrackingWorkerOptions options, FrameProcessor& processor, const std::vector<SenderRef>& senders,
                   BoundedQueue<RecordItem>& records, StatusBoard& status, std::atomic<std::size_t>& luma_in_flight,
                   std::atomic<std::uint64_t>& images_skipped);

    void on_begin(const SessionBegin& begin);
    void on_frame(CapturedFrame& frame);
    void on_end(const SessionEnd& end);

  private:
    void training_frame(CapturedFrame& f, RecordRow& r);
    std::optional<std::int64_t> tracking_frame(CapturedFrame& f, RecordRow& r);
    void keep_image(const cv::Mat& luma, RecordRow& r, std::size_t limit);
    void begin_schema(TakeStart& take);
    void send(const downstream::ParamPacket& packet);

    TrackingWorkerOptions opt_;
    FrameProcessor& processor_;
    const std::vector<SenderRef>& senders_;
    BoundedQueue<RecordItem>& records_;
    StatusBoard& status_;
    std::atomic<std::size_t>& luma_in_flight_;
    std::atomic<std::uint64_t>& images_skipped_;
    hal::SystemClock clock_;  // latency is real time, whatever clock the devices run on

    std::shared_ptr<const TakeStart> take_;  // null between takes
    std::optional<TimecodeStamper> stamper_;  // the take's: repeats and skips are judged within a take
    std::uint32_t tc_label_ = 0;              // the current frame's timecode label
    bool note_pending_ = false;              // the initialisation note goes with the take's first tracked row
    TakeStatistics stats_;
    std::shared_ptr<const downstream::PacketSchema> schema_;  // of the take; null: version 1
    std::string schema_note_;  // why the take sends version 1 although version 2 is selected
    std::array<std::uint8_t, downstream::kMaxPacketSize> image_{};
};

}  // namespace facecap::daemon
