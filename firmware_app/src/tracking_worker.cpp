// The tracking thread's work: frames tracked (or passed on untracked in a training take), packets sent, rows
// recorded, the take's statistics published.
#include "tracking_worker.hpp"

#include <chrono>
#include <thread>

namespace facecap::daemon {

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

bool is(const session::FrameRow& row, FrameState s) { return row.state == s; }

void put_timecode(const session::FrameRow& row, downstream::ParamPacket& p) {
    p.tc_hours = row.timecode.hours;
    p.tc_minutes = row.timecode.minutes;
    p.tc_seconds = row.timecode.seconds;
    p.tc_frames = row.timecode.frames;
    p.tc_drop_frame = row.timecode.drop_frame;
    p.tc_flag = static_cast<std::uint8_t>(row.tc_flag);
}

}  // namespace

std::vector<TransportTally> tally(const std::vector<SenderRef>& senders) {
    std::vector<TransportTally> t;
    for (const auto& s : senders) {
        const downstream::SenderStats st = s.sender->stats();
        t.push_back({st.offered, st.sent, st.lost, st.decimated});
    }
    return t;
}

// ---- TakeStatistics ----

void TakeStatistics::begin(const TakeStart& take, StatusBoard& board) {
    training_ = take.marker.training;
    latency_.clear();
    tracked_ = dropped_ = frames_ = 0;
    first_mono_ = last_mono_ = 0;
    residual_.reset();
    board.write([&](downstream::StatusSnapshot& s) {
        s.running = true;
        s.take_kind = training_ ? 1 : 0;
        s.session_id = take.marker.number;
        s.frames_tracked = s.frames_dropped = 0;
        s.fps = s.latency_p50_ms = s.latency_p99_ms = 0;
    });
}

void TakeStatistics::add(const session::FrameRow& row, std::optional<std::int64_t> latency_ns) {
    state_ = row.state;
    if (is(row, session::FrameState::Dropped)) ++dropped_;
    if (is(row, session::FrameState::Tracking)) ++tracked_;
    if (latency_ns) {
        latency_.add_ns(*latency_ns);
        residual_ = row.residual;
    }
    if (frames_ == 0) first_mono_ = row.mono_ns;
    last_mono_ = row.mono_ns;
    ++frames_;
}

void TakeStatistics::publish(StatusBoard& board, std::int64_t now_ns) {
    const bool quantiles = !training_ && now_ns >= next_quantiles_;
    if (quantiles) next_quantiles_ = now_ns + kSecond;
    board.write([&](downstream::StatusSnapshot& s) {
        s.frame_state = state_;
        s.frames_tracked = tracked_;
        s.frames_dropped = dropped_;
        if (residual_) s.last_residual = *residual_;
        if (frames_ > 1 && last_mono_ > first_mono_)
            s.fps = static_cast<float>(static_cast<double>(frames_ - 1) * 1e9 /
                                       static_cast<double>(last_mono_ - first_mono_));
        if (quantiles) {
            s.latency_p50_ms = static_cast<float>(latency_.p50_ms());
            s.latency_p99_ms = static_cast<float>(latency_.p99_ms());
        }
    });
}

void TakeStatistics::publish_end(StatusBoard& board) const {
    board.write([&](downstream::StatusSnapshot& s) {
        s.running = false;
        s.latency_p50_ms = static_cast<float>(latency_.p50_ms());
        s.latency_p99_ms = static_cast<float>(latency_.p99_ms());
    });
}

// ---- TrackingWorker ----

TrackingWorker::TrackingWorker(TrackingWorkerOptions options, FrameProcessor& processor,
                               const std::vector<SenderRef>& senders, BoundedQueue<RecordItem>& records,
                               StatusBoard& status, std::atomic<std::size_t>& luma_in_flight,
                               std::atomic<std::uint64_t>& images_skipped)
    : opt_(options),
      processor_(processor),
      senders_(senders),
      records_(records),
      status_(status),
      luma_in_flight_(luma_in_flight),
      images_skipped_(images_skipped) {}

void TrackingWorker::on_begin(const SessionBegin& begin) {
    auto take = std::make_shared<TakeStart>();
    take->marker = begin;
    // A training take does not track: the processor (and a newly selected model) waits for the next
    // tracking take.
    if (!begin.training) processor_.begin_take();
    take->au_names = processor_.au_names();
    take->model_path = processor_.model_path();
    take->model_info = processor_.model_info();
    take->transports = tally(senders_);
    if (!begin.training) begin_schema(*take);
    stamper_.emplace(opt_.timecode_rate, opt_.timecode_offset_ns);
    take_ = take;
    note_pending_ = true;
    stats_.begin(*take_, status_);
    records_.push(std::shared_ptr<const TakeStart>(std::move(take)));
}

// The take's packet schema: the AUs and the model it tracks with.
void TrackingWorker::begin_schema(TakeStart& take) {
    schema_.reset();
    schema_note_.clear();
    if (!opt_.schemas) return;
    downstream::SchemaInfo info = opt_.schema;
    info.au_names = take.au_names;
    for (const auto& [key, value] : take.model_info) {
        if (key == "name") info.model_name = value;
        if (key == "crc32") info.model_crc32 = value;
    }
    try {
        schema_ = std::make_shared<const downstream::PacketSchema>(std::move(info));
        opt_.schemas->publish(schema_);
        take.schema = schema_;
    } catch (const std::exception& e) {  // names the model gives: cannot happen for a valid bundle
        schema_note_ = std::string(e.what()) + ": this take sends packet version 1";
    }
}

void TrackingWorker::send(const downstream::ParamPacket& packet) {
    std::span<const std::uint8_t> bytes;
    if (schema_) {
        const std::size_t size = downstream::encode_v2_into(
            packet, *schema_, std::span<std::uint8_t, downstream::kMaxPacketSize>(image_));
        bytes = std::span<const std::uint8_t>(image_.data(), size);
    } else {
        downstream::encode_into(
            packet, std::span<std::uint8_t, downstream::kPacketSize>(image_.data(), downstream::kPacketSize));
        bytes = std::span<const std::uint8_t>(image_.data(), downstream::kPacketSize);
    }
    for (const auto& s : senders_) s.sender->offer_encoded(bytes);
}

void TrackingWorker::on_end(const SessionEnd& end) {
    take_.reset();
    stats_.publish_end(status_);
    records_.push(TakeEnd{end, tally(senders_)});
}

void TrackingWorker::on_frame(CapturedFrame& f) {
    if (!take_) return;  // cannot happen: frames only follow a Begin
    RecordRow r;
    r.row.seq = f.seq;
    r.row.mono_ns = f.mono_ns;
    r.row.real_ns = f.real_ns;
    r.row.stem = f.stem;
    const TimecodeStamp tc = stamper_->stamp(f.seq, f.real_ns);
    r.row.has_timecode = true;
    r.row.timecode = tc.tc;
    r.row.tc_flag = tc.flag;
    tc_label_ = tc.label;
    std::optional<std::int64_t> latency;
    if (take_->marker.training)
        training_frame(f, r);
    else
        latency = tracking_frame(f, r);
    stats_.add(r.row, latency);
    stats_.publish(status_, clock_.monotonic_ns());
    records_.push(std::move(r));
}

void TrackingWorker::keep_image(const cv::Mat& luma, RecordRow& r, std::size_t limit) {
    while (opt_.lossless_images && luma_in_flight_ >= limit) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (luma_in_flight_ < limit) {
        r.luma = luma.clone();
        ++luma_in_flight_;
    } else {
        ++images_skipped_;
    }
}

// Recorded losslessly, not tracked, nothing sent downstream.
void TrackingWorker::training_frame(CapturedFrame& f, RecordRow& r) {
    r.row.state = f.dropped ? FrameState::Dropped : FrameState::NotTracked;
    if (!f.dropped) keep_image(f.luma, r, opt_.training_luma_in_flight);
    f.drop_image();
}

// Tracks (or, for a frame dropped in the queue, repeats the last values), sends the packet; returns the
// latency of a tracked frame.
std::optional<std::int64_t> TrackingWorker::tracking_frame(CapturedFrame& f, RecordRow& r) {
    downstream::ParamPacket packet;
    packet.unit_id = opt_.unit_id;
    packet.session_id = take_->marker.number;
    packet.frame_seq = f.seq;
    packet.mono_ns = f.mono_ns;
    packet.real_ns = f.real_ns;
    put_timecode(r.row, packet);
    packet.tc_label = tc_label_;
    const bool was_dropped = f.dropped;
    if (was_dropped) {
        r.row.state = FrameState::Dropped;
        processor_.fill_dropped(packet);
    } else {
        processor_.track(f.luma, r.row, r.params, packet);
        if (note_pending_) {
            r.event = processor_.init_note();
            if (!schema_note_.empty()) r.event += (r.event.empty() ? "" : "; ") + schema_note_;
            note_pending_ = false;
        }
        if (opt_.record_images) keep_image(f.luma, r, opt_.luma_in_flight);
    }
    f.drop_image();  // the pooled image is free again before the packet is sent
    send(packet);
    // Dropped frames' packets are not latency samples (they measure the queue).
    if (was_dropped) return std::nullopt;
    const std::int64_t latency = clock_.monotonic_ns() - f.latency_start_ns;
    r.row.done_ns = f.mono_ns + latency;
    return latency;
}

}  // namespace facecap::daemon
