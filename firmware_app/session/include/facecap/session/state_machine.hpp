// Session state machine of facecapd: idle -> tracking -> stopping (and error), driven by button and Modbus.
#pragma once

#include <cstdint>
#include <string_view>

#include "facecap/session/types.hpp"

namespace facecap::session {

enum class SessionState : std::uint8_t { Idle = 0, Tracking = 1, Stopping = 2, Error = 3 };

enum class SessionEvent : std::uint8_t {
    ButtonPress = 0,   // debounced press of the unit's button: toggles a take
    ControlStart = 1,  // start request over Modbus
    ControlStop = 2,   // stop request over Modbus
    StopComplete = 3,  // the app finished closing the session it was told to stop
    Fault = 4,         // recording or capture failed (disk full, camera gone, ...)
    ClearError = 5,    // operator or controller acknowledges the error
};

// What the LED shows; the app turns a pattern into GPIO timing.
enum class LedPattern : std::uint8_t {
    Heartbeat = 0,   // idle: short blink every 2 s, ready for a take
    Solid = 1,       // tracking: on
    FastBlink = 2,   // stopping: 4 Hz
    ErrorFlash = 3,  // error: double flash every second
};

// What the app must do after an event. At most one of start_session / stop_session is set.
struct SessionActions {
    SessionState state = SessionState::Idle;  // state after the event
    bool start_session = false;               // open a new recording with `take` as its metadata
    bool stop_session = false;                // close the recording, then send StopComplete
    bool ignored = false;  // the event did nothing in this state (log it; reject a Modbus request)
    LedPattern led = LedPattern::Heartbeat;  // pattern for `state`
    TakeMetadata take;                       // metadata of the take to start (when start_session)
};

// Pure logic, no I/O, no threads: the caller serialises events. Rules (docs/sessions.md has the table):
// a press or ControlStart in Idle starts a take; a press or ControlStop in Tracking stops it; a press
// while Stopping is ignored (never queued: a bounce or double press must not start a surprise take);
// Fault from any state goes to Error (stopping an open session); ClearError leaves Error for Idle, or for
// Stopping while the faulted session's close has not completed.
class SessionStateMachine {
  public:
    SessionActions handle(SessionEvent event);
    SessionState state() const { return state_; }
    // True from a start_session until the StopComplete that follows its stop_session.
    bool session_open() const { return session_open_; }
    // Metadata for the next take (accepted in any state; a running take keeps what it started with).
    void set_take_metadata(const TakeMetadata& take) { next_take_ = take; }
    const TakeMetadata& next_take() const { return next_take_; }
    // Metadata of the open take (empty when no session is open).
    const TakeMetadata& current_take() const { return current_take_; }

  private:
    SessionActions result(bool ignored) const;
    SessionState state_ = SessionState::Idle;
    bool session_open_ = false;
    TakeMetadata next_take_;
    TakeMetadata current_take_;
};

LedPattern led_for(SessionState state);
std::string_view to_string(SessionState state);
std::string_view to_string(SessionEvent event);
std::string_view to_string(LedPattern pattern);

}  // namespace facecap::session
