// Plain data of a recorded session: frame rows, take metadata, session description and summary.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "facecap/frame_state.hpp"
#include "facecap/timecode.hpp"

namespace facecap::session {

// The rows file's state column: every FrameState (Dropped and NotTracked record no parameters).
using facecap::FrameState;

// One frame as the recorder stores it (the app converts tracker/hal results into this).
struct FrameRow {
    std::uint64_t seq = 0;          // camera frame sequence number
    std::int64_t mono_ns = 0;       // capture time, CLOCK_MONOTONIC
    std::int64_t real_ns = 0;       // capture time, CLOCK_REALTIME
    std::string stem;               // source frame name (replay from files); may be empty
    FrameState state = FrameState::Tracking;
    std::uint8_t view = 0;          // view (face model) index
    double rx = 0, ry = 0, rz = 0;  // pose, degrees
    double scale = 0;               // pixels per model unit
    double tx = 0, ty = 0;          // translation, pixels
    std::vector<float> au;          // animation unit values, in SessionInfo::au_names order
    float residual = 0;
    std::uint16_t iterations = 0;
    std::int64_t done_ns = 0;  // CLOCK_MONOTONIC when the packet was handed to the transports; 0 = never
    // SMPTE timecode of the frame (from its realtime capture stamp) and how it follows the previous row's;
    // has_timecode false: none (rows of files from before timecodes; written empty).
    bool has_timecode = false;
    Timecode timecode;
    TimecodeFlag tc_flag = TimecodeFlag::Ok;
};

// Take metadata set by the operator or over Modbus before a take; lands in the manifest.
struct TakeMetadata {
    std::string scene;
    std::string take;
    std::string actor;
    bool operator==(const TakeMetadata&) const = default;
};

// What is known about a session when it starts (written to manifest.yaml).
struct SessionInfo {
    std::string unit = "unit";                  // unit name, part of the session id: [A-Za-z0-9_]{1,32}
    std::string board;                          // board name (e.g. "rpi4")
    std::string model;                          // model bundle path or id
    std::string kind = "track";                 // "track" (a normal take) or "training" (luma for enrolment)
    // The model's description for the manifest's `model_info` map (name, path, crc32, date, ...); empty: none.
    std::vector<std::pair<std::string, std::string>> model_info;
    std::map<std::string, std::string> camera;  // camera settings (size, fps, exposure, ...)
    // Further manifest maps of string values, written after `camera` in this order (facecapd: `board_config`,
    // `tracker`, `calibration`, what `facecap replay` needs). Names [a-z0-9_]+, none a standard key.
    std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::string>>>> sections;
    TakeMetadata take;
    // Text keys summary.json repeats from the start of the take (facecapd: clock_sync, clock_source), names
    // [a-z0-9_]+ and no standard key.
    std::vector<std::pair<std::string, std::string>> summary_text;
    std::vector<std::string> au_names;  // one rows-file column per name: [A-Za-z0-9_.-]{1,32}
    std::int64_t start_real_ns = 0;     // CLOCK_REALTIME at start; also gives the session id's time
    std::int64_t start_mono_ns = 0;     // CLOCK_MONOTONIC at start
};

struct TransportCounters {
    std::uint64_t sent = 0;
    std::uint64_t lost = 0;
    bool operator==(const TransportCounters&) const = default;
};

// End-of-session figures (summary.json). Latencies are NaN (null in JSON) without samples.
struct Summary {
    std::string session_id;
    std::string status;                   // "closed" or "recovered"
    std::uint64_t frames_captured = 0;    // rows recorded
    std::uint64_t frames_tracked = 0;     // rows with state tracking
    std::uint64_t frames_lost = 0;        // rows with state lost
    std::uint64_t frames_recovering = 0;  // rows with state recovering
    std::uint64_t frames_dropped = 0;     // rows with state dropped
    std::uint64_t frames_not_tracked = 0;  // rows with state not tracked (training takes)
    std::uint64_t timecode_rows = 0;       // rows with a timecode
    std::uint64_t timecode_repeated = 0;   // of them, flagged repeated (the camera ran fast)
    std::uint64_t timecode_skipped = 0;    // flagged skipped (slow, or frames the camera lost)
    double fps = 0;                       // (rows - 1) / (last - first capture time), 0 below 2 rows
    double latency_ms_p50 = 0;
    double latency_ms_p99 = 0;
    std::uint64_t latency_samples = 0;
    std::map<std::string, TransportCounters> transports;
    std::vector<std::pair<std::string, double>> extra;  // extra numeric keys added by the app
    std::vector<std::pair<std::string, std::string>> extra_text;  // extra text keys (e.g. clock_sync)
    std::string error;     // why recording stopped early (write error), empty if it did not
    bool files_ok = true;  // summary.json and the final manifest were written and synced
};

// Configuration or file error when starting a session (names the path and the problem).
class SessionError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

}  // namespace facecap::session
