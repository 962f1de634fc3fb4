// Session state machine of facecapd: idle -> tracking -> stopping (and error), driven by button and Modbus.
#include "facecap/session/state_machine.hpp"

namespace facecap::session {

SessionActions SessionStateMachine::result(bool ignored) const {
    SessionActions a;
    a.state = state_;
    a.ignored = ignored;
    a.led = led_for(state_);
    return a;
}

SessionActions SessionStateMachine::handle(SessionEvent event) {
    using E = SessionEvent;
    switch (state_) {
        case SessionState::Idle:
            if (event == E::ButtonPress || event == E::ControlStart) {
                state_ = SessionState::Tracking;
                session_open_ = true;
                current_take_ = next_take_;
                SessionActions a = result(false);
                a.start_session = true;
                a.take = current_take_;
                return a;
            }
            if (event == E::Fault) {
                state_ = SessionState::Error;
                return result(false);
            }
            return result(true);  // ControlStop, StopComplete, ClearError: nothing to do

        case SessionState::Tracking:
            if (event == E::ButtonPress || event == E::ControlStop || event == E::Fault) {
                state_ = event == E::Fault ? SessionState::Error : SessionState::Stopping;
                SessionActions a = result(false);
                a.stop_session = true;  // on a fault too: close the take, keeping what was recorded
                return a;
            }
            return result(true);  // ControlStart (already running), StopComplete (none asked), ClearError

        case SessionState::Stopping:
            if (event == E::StopComplete) {
                state_ = SessionState::Idle;
                session_open_ = false;
                current_take_ = {};
                return result(false);
            }
            if (event == E::Fault) {
                state_ = SessionState::Error;  // the stop already asked for is still under way
                return result(false);
            }
            return result(true);  // ButtonPress, ControlStart, ControlStop, ClearError: wait for the close

        case SessionState::Error:
            if (event == E::StopComplete && session_open_) {
                session_open_ = false;  // the faulted take is closed; stay in Error until cleared
                current_take_ = {};
                return result(false);
            }
            if (event == E::ClearError) {
                state_ = session_open_ ? SessionState::Stopping : SessionState::Idle;
                return result(false);
            }
            return result(true);  // no take starts from Error; a second Fault changes nothing
    }
    return result(true);
}

LedPattern led_for(SessionState state) {
    switch (state) {
        case SessionState::Idle:
            return LedPattern::Heartbeat;
        case SessionState::Tracking:
            return LedPattern::Solid;
        case SessionState::Stopping:
            return LedPattern::FastBlink;
        case SessionState::Error:
            return LedPattern::ErrorFlash;
    }
    return LedPattern::ErrorFlash;
}

std::string_view to_string(SessionState state) {
    switch (state) {
        case SessionState::Idle:
            return "idle";
        case SessionState::Tracking:
            return "tracking";
        case SessionState::Stopping:
            return "stopping";
        case SessionState::Error:
            return "error";
    }
    return "?";
}

std::string_view to_string(SessionEvent event) {
    switch (event) {
        case SessionEvent::ButtonPress:
            return "button_press";
        case SessionEvent::ControlStart:
            return "control_start";
        case SessionEvent::ControlStop:
            return "control_stop";
        case SessionEvent::StopComplete:
            return "stop_complete";
        case SessionEvent::Fault:
            return "fault";
        case SessionEvent::ClearError:
            return "clear_error";
    }
    return "?";
}

std::string_view to_string(LedPattern pattern) {
    switch (pattern) {
        case LedPattern::Heartbeat:
            return "heartbeat";
        case LedPattern::Solid:
            return "solid";
        case LedPattern::FastBlink:
            return "fast_blink";
        case LedPattern::ErrorFlash:
            return "error_flash";
    }
    return "?";
}

}  // namespace facecap::session
