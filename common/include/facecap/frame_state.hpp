// The state of one frame: the one type the tracking stage, the rows file (frames.csv), the parameter packet
// and the status registers share (docs/sessions.md "frames.csv", docs/protocol.md "state").
#pragma once

#include <cstdint>

namespace facecap {

// Tracking, Lost and Recovering are tracker::TrackState's values (the tracking stage maps them, checked by
// static_asserts there). Dropped: the frame lost its image in the queue (tracking fell behind), so it has no
// parameters. NotTracked: a frame of a training take (recorded for enrolment, never tracked); it is never
// sent in a packet.
enum class FrameState : std::uint8_t { Tracking = 0, Lost = 1, Recovering = 2, Dropped = 3, NotTracked = 4 };

inline constexpr FrameState kLastFrameState = FrameState::NotTracked;  // frames.csv holds 0..4
inline constexpr FrameState kLastPacketState = FrameState::Dropped;    // a packet carries 0..3

// `value` as a FrameState when it names one no later than `last`, else false (for bytes read from outside).
inline constexpr bool frame_state_from(unsigned value, FrameState& out, FrameState last = kLastFrameState) {
    if (value > static_cast<unsigned>(last)) return false;
    out = static_cast<FrameState>(value);
    return true;
}

// The state's name in files people read (exports, logs): tracking, lost, recovering, dropped, not_tracked.
inline constexpr const char* to_string(FrameState s) {
    switch (s) {
        case FrameState::Tracking:
            return "tracking";
        case FrameState::Lost:
            return "lost";
        case FrameState::Recovering:
            return "recovering";
        case FrameState::Dropped:
            return "dropped";
        case FrameState::NotTracked:
            return "not_tracked";
    }
    return "unknown";
}

}  // namespace facecap
