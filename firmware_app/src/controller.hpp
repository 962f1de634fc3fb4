// Controller: the thread-safe owner of facecapd's session state machine. Button, Modbus, control socket,
// recording thread and signals post events here; the capture thread collects the resulting session markers.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/hal/clock.hpp"
#include "facecap/hal/gpio.hpp"
#include "facecap/session/state_machine.hpp"
#include "pipeline_types.hpp"

namespace facecap::daemon {

// What the capture thread must insert into the frame stream, in order.
struct PendingAction {
    enum class Kind { Begin, End };
    Kind kind = Kind::Begin;
    SessionBegin begin;  // Kind::Begin
    std::string reason;  // Kind::End
};

struct ControllerOptions {
    std::filesystem::path sessions_root;
    std::string unit = "unit";         // session unit name ([A-Za-z0-9_]{1,32})
    std::uint64_t min_free_bytes = 0;  // a take needs this much free space on the sessions' file system
    hal::Clock* clock = nullptr;       // start times of takes (required)
    std::function<void(const std::string&)> log;  // one line per decision (stderr / journal)
    // Free space of the sessions' file system; default session::free_disk_bytes (a seam for tests).
    std::function<std::uint64_t(const std::filesystem::path&)> free_bytes;
    // Why a tracking take cannot start now ("" when it can): the unit has no model yet. A refused start
    // leaves the state as it is (Idle) and is logged with this text; training takes need no model.
    std::function<std::string()> tracking_problem;
};

class Controller {
  public:
    explicit Controller(ControllerOptions options);

    // A debounced press of the unit's button (origin "gpio", "script:start", "socket", ...).
    session::SessionActions button(std::string_view origin);
    // The button held for gpio.button.long_press_ms: in Idle it starts a training take; in any other
    // state it acts like a press (stops a running take).
    session::SessionActions long_press(std::string_view origin);
    // Starts a training take (Modbus COMMAND 3, socket `train-take start`). False: refused.
    bool control_start_training(std::string_view origin);
    // True while the open take (or the last one) is a training take.
    bool training_take() const;
    // Modbus or socket requests. False: refused (the Modbus write gets exception 04). A stop while in
    // Error acknowledges the error (ClearError): Modbus has no other way to leave Error.
    bool control_start(std::string_view origin);
    bool control_stop(std::string_view origin);
    bool clear_error(std::string_view origin);
    // Recording or capture failed: Error (an open take is stopped so what was recorded is closed).
    void fault(const std::string& reason);
    // The recording thread closed the take it was told to stop.
    void stop_complete(const std::string& session_id);
    // Metadata for the next take (any state; a running take keeps its own).
    void set_take(const session::TakeMetadata& take, std::string_view origin);
    session::TakeMetadata next_take() const;

    // Session markers for the capture thread to put into the stream (oldest first).
    std::vector<PendingAction> take_pending();
    bool has_pending() const;

    session::SessionState state() const;
    bool session_open() const;
    session::LedPattern led() const;
    std::string last_error() const;
    std::uint32_t session_number() const;  // current or last take, 0 before the first
    // "state=tracking session=... take=... error=..." for the control socket; " model=none" at the end while
    // tracking takes are refused for want of a model.
    std::string status_line() const;

    // Incremented on every state change; the main loop waits on it.
    std::uint64_t changes() const;
    void wait_change(std::uint64_t seen, std::chrono::milliseconds timeout) const;
    // Wakes wait_change() (e.g. a signal arrived).
    void notify();

  private:
    session::SessionActions handle_locked(session::SessionEvent event, std::string_view origin,
                                          const std::string& reason = {}, bool training = false);
    bool disk_ok_locked(std::string& problem);
    bool tracking_refused_locked(session::SessionEvent event, std::string_view origin, bool training);
    void log(const std::string& line) const;

    ControllerOptions opt_;
    mutable std::mutex mu_;
    mutable std::condition_variable changed_;
    session::SessionStateMachine machine_;
    std::deque<PendingAction> pending_;
    std::string last_error_;
    std::uint32_t session_number_ = 0;
    std::string session_id_;
    std::uint64_t changes_ = 0;
    bool training_ = false;  // the open (or last) take is a training take
};

// Parses the control socket's `take scene=.. take=.. actor=..` arguments (values may be "double quoted"
// with \" and \\ escapes; keys not given keep `current`'s value). Throws std::invalid_argument naming the
// bad word.
session::TakeMetadata parse_take_arguments(std::string_view args, const session::TakeMetadata& current);

// The GPIO LED state showing a session state's pattern (hal has no fast blink: Stopping, which lasts until
// the recorder is closed, shows steady like Tracking).
hal::LedState led_state_for(session::LedPattern pattern);

// A log line as it may go to stderr (the journal): control characters (newline, ESC, ...) escaped as \xNN,
// so text from a client (a SCENE register, a control-socket command) cannot forge or colour lines.
std::string printable_log_line(std::string_view line);

}  // namespace facecap::daemon
