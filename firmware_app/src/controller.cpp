// Controller: serialises session events from every thread through the session state machine.
#include "controller.hpp"

#include <stdexcept>
#include <system_error>

#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/recorder.hpp"
#include "facecap/session/session_id.hpp"

namespace facecap::daemon {

using session::SessionEvent;
using session::SessionState;

Controller::Controller(ControllerOptions options) : opt_(std::move(options)) {
    if (!opt_.clock) throw std::invalid_argument("controller: no clock");
    if (!opt_.free_bytes)
        opt_.free_bytes = [](const std::filesystem::path& p) { return session::free_disk_bytes(p); };
}

void Controller::log(const std::string& line) const {
    if (opt_.log) opt_.log(line);
}

bool Controller::disk_ok_locked(std::string& problem) {
    std::error_code ec;
    std::filesystem::create_directories(opt_.sessions_root, ec);
    if (ec) {
        problem = opt_.sessions_root.string() + ": cannot create the sessions folder: " + ec.message();
        return false;
    }
    std::uint64_t free = 0;
    try {
        free = opt_.free_bytes(opt_.sessions_root);
    } catch (const std::exception& e) {
        problem = e.what();
        return false;
    }
    log("free disk space before the take: " + std::to_string(free) + " bytes (" +
        std::to_string(free / (1024 * 1024)) + " MiB) in " + opt_.sessions_root.string());
    if (free < opt_.min_free_bytes) {
        problem = opt_.sessions_root.string() + ": disk full: " + std::to_string(free) +
                  " bytes free, a take needs at least " + std::to_string(opt_.min_free_bytes);
        return false;
    }
    return true;
}

// A tracking take asked for while the unit has no model: refused, the state stays (mu_ held).
bool Controller::tracking_refused_locked(SessionEvent event, std::string_view origin, bool training) {
    if (training || !opt_.tracking_problem) return false;
    const std::string problem = opt_.tracking_problem();
    if (problem.empty()) return false;
    log(std::string(session::to_string(event)) + " from " + std::string(origin) + " refused: " + problem);
    return true;
}

session::SessionActions Controller::handle_locked(SessionEvent event, std::string_view origin,
                                                  const std::string& reason, bool training) {
    const SessionState before = machine_.state();
    const bool starts = (event == SessionEvent::ButtonPress || event == SessionEvent::ControlStart) &&
                        before == SessionState::Idle;
    if (starts && tracking_refused_locked(event, origin, training)) {
        session::SessionActions a;
        a.state = before;
        a.led = session::led_for(before);
        a.ignored = true;
        return a;
    }
    // A take only starts with room on the disk; otherwise the start becomes a fault (LED shows error).
    if (starts) {
        std::string problem;
        if (!disk_ok_locked(problem)) {
            log(std::string(session::to_string(event)) + " from " + std::string(origin) +
                " refused: " + problem);
            last_error_ = problem;
            session::SessionActions a = machine_.handle(SessionEvent::Fault);
            a.ignored = true;  // the start itself did not happen
            ++changes_;
            changed_.notify_all();
            return a;
        }
    }
    session::SessionActions a = machine_.handle(event);
    if (event == SessionEvent::Fault) last_error_ = reason;
    if (a.ignored) {
        log(std::string(session::to_string(event)) + " from " + std::string(origin) + " ignored in state " +
            std::string(session::to_string(before)));
        return a;
    }
    if (a.start_session) {
        PendingAction p;
        p.kind = PendingAction::Kind::Begin;
        p.begin.take = a.take;
        p.begin.training = training;
        training_ = training;
        p.begin.start_mono_ns = opt_.clock->monotonic_ns();
        p.begin.start_real_ns = opt_.clock->realtime_ns();
        try {
            p.begin.expected_id =
                session::next_session_id(opt_.sessions_root, opt_.unit, p.begin.start_real_ns);
            if (auto parts = session::parse_session_id(p.begin.expected_id))
                p.begin.number = static_cast<std::uint32_t>(parts->number);
        } catch (const std::exception& e) {
            log(std::string("session id: ") + e.what());
        }
        session_number_ = p.begin.number;
        session_id_ = p.begin.expected_id;
        pending_.push_back(std::move(p));
    }
    if (a.stop_session) {
        PendingAction p;
        p.kind = PendingAction::Kind::End;
        p.reason = event == SessionEvent::Fault
                       ? "fault: " + reason
                       : std::string(session::to_string(event)) + " from " + std::string(origin);
        pending_.push_back(std::move(p));
    }
    log(std::string(session::to_string(event)) + (training && a.start_session ? " (training take)" : "") +
        " from " + std::string(origin) + ": " + std::string(session::to_string(before)) + " -> " +
        std::string(session::to_string(a.state)) +
        (event == SessionEvent::Fault ? " (" + reason + ")" : ""));
    ++changes_;
    changed_.notify_all();
    return a;
}

session::SessionActions Controller::button(std::string_view origin) {
    std::lock_guard lock(mu_);
    return handle_locked(SessionEvent::ButtonPress, origin);
}

session::SessionActions Controller::long_press(std::string_view origin) {
    std::lock_guard lock(mu_);
    const bool idle = machine_.state() == SessionState::Idle;
    return handle_locked(SessionEvent::ButtonPress, origin, {}, idle);
}

bool Controller::control_start_training(std::string_view origin) {
    std::lock_guard lock(mu_);
    return handle_locked(SessionEvent::ControlStart, origin, {}, true).start_session;
}

bool Controller::training_take() const {
    std::lock_guard lock(mu_);
    return training_;
}

bool Controller::control_start(std::string_view origin) {
    std::lock_guard lock(mu_);
    return handle_locked(SessionEvent::ControlStart, origin).start_session;
}

bool Controller::control_stop(std::string_view origin) {
    std::lock_guard lock(mu_);
    if (machine_.state() == SessionState::Error)
        return !handle_locked(SessionEvent::ClearError, origin).ignored;
    return handle_locked(SessionEvent::ControlStop, origin).stop_session;
}

bool Controller::clear_error(std::string_view origin) {
    std::lock_guard lock(mu_);
    return !handle_locked(SessionEvent::ClearError, origin).ignored;
}

void Controller::fault(const std::string& reason) {
    std::lock_guard lock(mu_);
    handle_locked(SessionEvent::Fault, "pipeline", reason);
}

void Controller::stop_complete(const std::string& session_id) {
    std::lock_guard lock(mu_);
    handle_locked(SessionEvent::StopComplete, session_id.empty() ? "recorder" : "recorder " + session_id);
}

namespace {
// scene="..." take="..." actor="..." with the client's text escaped (no raw newline, ESC or bad UTF-8).
std::string quoted_take(const session::TakeMetadata& t) {
    using session::internal::quote_string;
    return "scene=" + quote_string(t.scene) + " take=" + quote_string(t.take) + " actor=" + quote_string(t.actor);
}
}  // namespace

std::string printable_log_line(std::string_view line) {
    std::string out;
    out.reserve(line.size());
    for (const char ch : line) {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 0x20 || c == 0x7f) {
            static const char hex[] = "0123456789abcdef";
            out += "\\x";
            out += hex[c >> 4];
            out += hex[c & 15];
        } else {
            out += ch;
        }
    }
    return out;
}

void Controller::set_take(const session::TakeMetadata& take, std::string_view origin) {
    std::lock_guard lock(mu_);
    machine_.set_take_metadata(take);
    log("take metadata for the next take from " + std::string(origin) + ": " + quoted_take(take));
}

session::TakeMetadata Controller::next_take() const {
    std::lock_guard lock(mu_);
    return machine_.next_take();
}

std::vector<PendingAction> Controller::take_pending() {
    std::lock_guard lock(mu_);
    std::vector<PendingAction> out(std::make_move_iterator(pending_.begin()),
                                   std::make_move_iterator(pending_.end()));
    pending_.clear();
    return out;
}

bool Controller::has_pending() const {
    std::lock_guard lock(mu_);
    return !pending_.empty();
}

SessionState Controller::state() const {
    std::lock_guard lock(mu_);
    return machine_.state();
}

bool Controller::session_open() const {
    std::lock_guard lock(mu_);
    return machine_.session_open();
}

session::LedPattern Controller::led() const {
    std::lock_guard lock(mu_);
    return session::led_for(machine_.state());
}

std::string Controller::last_error() const {
    std::lock_guard lock(mu_);
    return last_error_;
}

std::uint32_t Controller::session_number() const {
    std::lock_guard lock(mu_);
    return session_number_;
}

std::string Controller::status_line() const {
    std::lock_guard lock(mu_);
    const auto& t = machine_.session_open() ? machine_.current_take() : machine_.next_take();
    std::string s = "state=" + std::string(session::to_string(machine_.state())) +
                    " open=" + (machine_.session_open() ? "1" : "0") +
                    " kind=" + (training_ ? "training" : "track") + " session=" + session_id_ + " " +
                    quoted_take(t);
    if (!last_error_.empty()) s += " error=\"" + last_error_ + "\"";
    if (opt_.tracking_problem && !opt_.tracking_problem().empty()) s += " model=none";
    return s;
}

std::uint64_t Controller::changes() const {
    std::lock_guard lock(mu_);
    return changes_;
}

void Controller::wait_change(std::uint64_t seen, std::chrono::milliseconds timeout) const {
    std::unique_lock lock(mu_);
    changed_.wait_for(lock, timeout, [&] { return changes_ != seen; });
}

void Controller::notify() {
    std::lock_guard lock(mu_);
    ++changes_;
    changed_.notify_all();
}

session::TakeMetadata parse_take_arguments(std::string_view args, const session::TakeMetadata& current) {
    session::TakeMetadata t = current;
    std::size_t i = 0;
    auto skip_space = [&] {
        while (i < args.size() && (args[i] == ' ' || args[i] == '\t')) ++i;
    };
    skip_space();
    while (i < args.size()) {
        const std::size_t key_start = i;
        while (i < args.size() && args[i] != '=' && args[i] != ' ' && args[i] != '\t') ++i;
        const std::string key(args.substr(key_start, i - key_start));
        if (i >= args.size() || args[i] != '=')
            throw std::invalid_argument("take: '" + key + "' is not key=value (keys: scene, take, actor)");
        ++i;
        std::string value;
        if (i < args.size() && args[i] == '"') {
            ++i;
            bool closed = false;
            while (i < args.size()) {
                char c = args[i++];
                if (c == '\\' && i < args.size()) {
                    value += args[i++];
                } else if (c == '"') {
                    closed = true;
                    break;
                } else {
                    value += c;
                }
            }
            if (!closed) throw std::invalid_argument("take: the quoted value of '" + key + "' is not closed");
        } else {
            while (i < args.size() && args[i] != ' ' && args[i] != '\t') value += args[i++];
        }
        if (value.size() > 32)
            throw std::invalid_argument("take: " + key + " is " + std::to_string(value.size()) +
                                        " bytes, at most 32 (like the Modbus text registers)");
        if (key == "scene")
            t.scene = value;
        else if (key == "take")
            t.take = value;
        else if (key == "actor")
            t.actor = value;
        else
            throw std::invalid_argument("take: unknown key '" + key + "' (keys: scene, take, actor)");
        skip_space();
    }
    return t;
}

hal::LedState led_state_for(session::LedPattern pattern) {
    switch (pattern) {
        case session::LedPattern::Heartbeat:
            return hal::LedState::idle;
        case session::LedPattern::Solid:
        case session::LedPattern::FastBlink:
            return hal::LedState::tracking;
        case session::LedPattern::ErrorFlash:
            return hal::LedState::error;
    }
    return hal::LedState::error;
}

}  // namespace facecap::daemon
