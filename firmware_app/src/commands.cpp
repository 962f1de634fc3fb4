// The control socket's commands and the Modbus control handler.
#include "commands.hpp"

#include <cmath>
#include <stdexcept>

#include "log.hpp"

namespace facecap::daemon {

namespace {

std::string trimmed(std::string_view a) {
    std::string v(a);
    while (!v.empty() && v.back() == ' ') v.pop_back();
    while (!v.empty() && v.front() == ' ') v.erase(v.begin());
    return v;
}

std::string ok_or_refused(bool ok, const Controller& c) {
    return ok ? std::string("ok") : "refused " + c.status_line();
}

void add_button_commands(control::ControlSocket& s, const CommandTargets& t) {
    hal::Gpio& gpio = t.gpio;
    s.add_command("status", [&gpio](std::string_view) {
        return "led=" + std::string(hal::led_state_name(gpio.led())) + " presses=" + std::to_string(gpio.press_count());
    });
    if (!t.sim_button) return;
    hal::SimGpio& button = *t.sim_button;
    s.add_command("press", [&button](std::string_view) {
        button.press("socket");
        return std::string("ok");
    });
    // `hold SECONDS`: the button goes down now and up SECONDS later on the Clock (a long press).
    s.add_command("hold", [&button](std::string_view a) {
        try {
            button.hold(parse_hold_seconds(a), "socket");
            return std::string("ok");
        } catch (const std::invalid_argument& e) {
            return std::string(e.what());
        }
    });
}

void add_take_commands(control::ControlSocket& s, Controller& c) {
    s.add_command("take", [&c](std::string_view a) {
        try {
            const session::TakeMetadata t = parse_take_arguments(a, c.next_take());
            c.set_take(t, "socket");
            return "ok scene=\"" + t.scene + "\" take=\"" + t.take + "\" actor=\"" + t.actor + "\"";
        } catch (const std::invalid_argument& e) {
            return std::string("error ") + e.what();
        }
    });
    s.add_command("start", [&c](std::string_view) { return ok_or_refused(c.control_start("socket"), c); });
    s.add_command("stop", [&c](std::string_view) { return ok_or_refused(c.control_stop("socket"), c); });
    s.add_command("clear-error", [&c](std::string_view) { return ok_or_refused(c.clear_error("socket"), c); });
    s.add_command("train-take", [&c](std::string_view a) {
        const std::string v = trimmed(a);
        if (v == "start") return ok_or_refused(c.control_start_training("socket"), c);
        if (v == "stop") {
            if (!c.training_take() || !c.session_open())
                return "refused no training take running: " + c.status_line();
            return ok_or_refused(c.control_stop("socket"), c);
        }
        return std::string("error train-take: expected start or stop, got '") + v + "'";
    });
}

void add_model_commands(control::ControlSocket& s, ModelCatalog& models) {
    s.add_command("models", [&models](std::string_view) {
        models.refresh();
        const std::string active = models.active_name();
        std::string out = "ok active=" + (active.empty() ? std::string("none") : active);
        for (const auto& e : models.entries()) out += " " + e.name;
        return out;
    });
    s.add_command("select-model", [&models](std::string_view a) {
        const std::string v = trimmed(a);
        if (const Status selected = models.select(v); !selected) {
            log_line("select-model from socket refused: " + selected.error());
            return "error " + selected.error();
        }
        log_line("select-model from socket: " + v + " (used from the next take)");
        return "ok active=" + models.active_name() + " (from the next take)";
    });
}

}  // namespace

hal::Nanos parse_hold_seconds(std::string_view args) {
    const std::string v = trimmed(args);
    double seconds = -1;
    std::size_t used = 0;
    try {
        seconds = std::stod(v, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (v.empty() || used != v.size() || !(seconds >= 0) || seconds > 3600)
        throw std::invalid_argument("error hold: expected SECONDS (0..3600), got '" + v + "'");
    return static_cast<hal::Nanos>(std::llround(seconds * 1e9));
}

std::string register_socket_commands(control::ControlSocket& socket, const CommandTargets& t) {
    add_button_commands(socket, t);
    add_take_commands(socket, t.controller);
    add_model_commands(socket, t.models);
    Controller& c = t.controller;
    Pipeline& p = t.pipeline;
    socket.add_command("state", [&c, &p](std::string_view) {
        const downstream::StatusSnapshot s = p.status();
        return c.status_line() + " frames_tracked=" + std::to_string(s.frames_tracked) +
               " frames_dropped=" + std::to_string(s.frames_dropped);
    });
    return std::string(t.sim_button ? "press, hold, " : "") +
           "status, take, start, stop, train-take, models, select-model, clear-error, state";
}

bool ModbusControl::on_start() { return t_.controller.control_start("modbus"); }
bool ModbusControl::on_stop() { return t_.controller.control_stop("modbus"); }
bool ModbusControl::on_start_training() { return t_.controller.control_start_training("modbus"); }

bool ModbusControl::on_metadata(const std::string& scene, const std::string& take, const std::string& actor) {
    t_.controller.set_take({scene, take, actor}, "modbus");
    return true;
}

bool ModbusControl::on_select_model(int index) {
    const Status selected = t_.models.select_index(index);
    const std::string what = "select model " + std::to_string(index) + " from modbus";
    log_line(selected ? what + ": " + t_.models.active_name() + " (used from the next take)"
                      : what + " refused: " + selected.error());
    return selected.ok();
}

}  // namespace facecap::daemon
