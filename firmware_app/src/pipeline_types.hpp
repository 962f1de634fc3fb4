// What travels between facecapd's threads: captured frames, session markers and rows to record.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/downstream/schema.hpp"
#include "facecap/session/types.hpp"

namespace facecap::daemon {

// One frame from the capture thread. `dropped` frames lost their image in the queue (tracking fell
// behind); they keep their place so the recording still gets a row for them (state 3).
struct CapturedFrame {
    std::uint64_t seq = 0;
    std::int64_t mono_ns = 0;  // capture time (the camera's clock)
    std::int64_t real_ns = 0;
    // Start of the latency measurement, on CLOCK_MONOTONIC: the sensor timestamp for a real-time source,
    // the arrival at the capture thread for a replay (asfast or virtual time), whose timestamps are made up.
    std::int64_t latency_start_ns = 0;
    std::string stem;
    cv::Mat luma;  // CV_8UC1, owned (a device buffer is copied into the capture thread's pool first)
    bool dropped = false;

    void drop_image() {
        luma.release();
        dropped = true;
    }
};

// A transport's cumulative counters at a take boundary (per-take figures are differences).
struct TransportTally {
    std::uint64_t offered = 0, sent = 0, lost = 0, decimated = 0;
};

// Start of a take, in stream order: every frame after it belongs to the take. Made by the capture thread,
// never changed after.
struct SessionBegin {
    std::uint32_t number = 0;  // the session id's counter: packets and status registers carry it
    std::string expected_id;   // the id the recorder is expected to choose (checked and logged)
    session::TakeMetadata take;
    bool training = false;  // a training take: frames are recorded losslessly, not tracked, nothing is sent
    std::int64_t start_mono_ns = 0;
    std::int64_t start_real_ns = 0;
};

// End of the take: the recorder closes when it reaches the recording thread.
struct SessionEnd {
    std::string reason;
    std::uint64_t camera_dropped = 0;  // frames the camera lost before the capture thread got them
    std::uint64_t camera_unreadable = 0;  // frames the camera could not read (a slot it knew: a dropped row)
    std::uint64_t unrecorded = 0;      // dropped placeholders discarded by the frame queue
};

// A take as the tracking thread began it, for the recording thread: made once, then read only.
struct TakeStart {
    SessionBegin marker;
    // The model the processor tracks the take with.
    std::vector<std::string> au_names;
    std::string model_path;
    std::vector<std::pair<std::string, std::string>> model_info;
    std::vector<TransportTally> transports;  // one per sender, before the take's first packet
    // Packet version 2: the take's packet schema (recorded as packet_schema.json); null: version 1.
    std::shared_ptr<const downstream::PacketSchema> schema;
};

// The end of a take as the tracking thread saw it, after the take's last packet.
struct TakeEnd {
    SessionEnd marker;
    std::vector<TransportTally> transports;
};

using PipelineItem = std::variant<CapturedFrame, SessionBegin, SessionEnd>;

// A row for the recording thread, with what the error measure needs.
struct RecordRow {
    session::FrameRow row;
    std::vector<double>
        params;         // raw tracker parameters [rx, ry, rz, scale, tx, ty, alpha...]; empty if dropped
    cv::Mat luma;       // a copy for record.frames, or empty
    std::string event;  // an events.log line to write before the row (e.g. the initialisation)
};

using RecordItem = std::variant<RecordRow, std::shared_ptr<const TakeStart>, TakeEnd>;

}  // namespace facecap::daemon
