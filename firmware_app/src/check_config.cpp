// `facecapd --check-config`: file checks and hardware probes, one line each.
#include "check_config.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <system_error>

#include "facecap/board/factory.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/hal/exit_code.hpp"
#include "facecap/hal/sim_timeline.hpp"

namespace facecap::daemon {

namespace fs = std::filesystem;

namespace {

std::string camera_probe(const board::BoardConfig& b) {
    hal::SystemClock clock;
    const std::unique_ptr<hal::Camera> camera = board::make_camera(b, clock);
    const hal::CameraConfig c = camera->config();
    char rate[32];
    std::snprintf(rate, sizeof rate, "%g", c.fps);
    return camera->describe() + ": " + std::to_string(c.width) + "x" + std::to_string(c.height) + " @ " +
           rate + " fps configured (not started)";
}

std::string gpio_probe(const board::BoardConfig& b) {
    hal::SystemClock clock;
    hal::GpioOptions o = board::gpio_options(b, clock);
    const std::string backend = b.text("gpio.backend");
    if (backend == "sim") o.sim_timeline = std::make_shared<hal::SimTimeline>();  // as make_devices links it
    const std::unique_ptr<hal::Gpio> gpio = hal::create_gpio(backend, o);
    if (backend == "sim") return "sim button (script \"" + o.sim_script + "\")";
    return "chip " + o.chip + ": button line " + std::to_string(o.button_line) +
           (o.led_line >= 0 ? ", LED line " + std::to_string(o.led_line) : std::string()) +
           " requested and released";
}

std::string serial_probe(const std::string& device) {
    struct stat st {};
    if (::stat(device.c_str(), &st) != 0) throw std::runtime_error(device + ": " + std::strerror(errno));
    if (!S_ISCHR(st.st_mode)) throw std::runtime_error(device + ": not a character device (a serial port)");
    if (::access(device.c_str(), R_OK | W_OK) != 0)
        throw std::runtime_error(device + ": cannot open for reading and writing: " + std::strerror(errno));
    return device + ": serial device present";
}

std::string how_to_add_a_model(const DaemonConfig& cfg) {
    return "copy <actor>.fcm into " + cfg.models_dir.string() +
           " and select it (select-model NAME on the control socket, SELECT_MODEL over Modbus)";
}

CheckLine check_model(const DaemonConfig& cfg) {
    if (!model_installed(cfg))
        return {"model", CheckOutcome::note,
                "no model installed (model.path " + cfg.model_path.string() +
                    ": no such file): the daemon will start and wait for one; " + how_to_add_a_model(cfg)};
    try {
        const std::unique_ptr<ModelSlot> slot = load_startup_model(cfg);
        return {"model", CheckOutcome::ok, model_line(cfg, *slot->startup_bundle())};
    } catch (const ConfigError& e) {
        return {"model", CheckOutcome::failed, e.what()};
    }
}

// A device probe, or NOT CHECKED with --offline.
CheckLine probe(const std::string& part, const CheckOptions& options,
                const std::function<std::string()>& run) {
    if (options.offline) return {part, CheckOutcome::not_checked, "--offline: the device is not opened"};
    try {
        return {part, CheckOutcome::ok, run()};
    } catch (const std::exception& e) {
        return {part, CheckOutcome::failed, e.what()};
    }
}

CheckLine check_downstream(const DaemonConfig& cfg) {
    std::string peers;
    const TransportsConfig& t = cfg.transports;
    if (t.modbus_tcp) peers += "modbus " + t.modbus_tcp->host + ":" + std::to_string(t.modbus_tcp->port);
    if (t.udp)
        peers += (peers.empty() ? "" : ", ") + std::string("udp ") + t.udp->host + ":" +
                 std::to_string(t.udp->port);
    if (peers.empty()) return {"downstream", CheckOutcome::ok, "no network transport enabled"};
    return {"downstream", CheckOutcome::not_checked, peers + ": the receivers are not contacted"};
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& e : v) s += (s.empty() ? "" : ", ") + e;
    return s;
}

// The Modbus control server: a WARNING when it listens beyond loopback and its allow-list admits everyone.
CheckLine check_control(const DaemonConfig& cfg) {
    if (!cfg.control)
        return {"control", CheckOutcome::ok, "Modbus control server off (control.modbus.enabled)"};
    const downstream::ControlServerConfig& c = *cfg.control;
    const std::string where = "Modbus control server on " + c.bind_address + ":" + std::to_string(c.port);
    const std::string list = c.allow_list.empty() ? "[] (empty)" : "[ " + joined(c.allow_list) + " ]";
    const bool loopback = c.bind_address.rfind("127.", 0) == 0;
    if (!loopback && downstream::AllowList(c.allow_list).admits_everyone())
        return {
            "control", CheckOutcome::warning,
            where + " admits every address (control.modbus.allow " + list +
                "): anyone who reaches the unit can start and stop takes; narrow it to the studio's subnet, "
                "e.g. [ \"192.168.1.0/24\" ]"};
    return {"control", CheckOutcome::ok, where + ", clients from control.modbus.allow " + list};
}

}  // namespace

bool model_installed(const DaemonConfig& cfg) {
    std::error_code ec;
    return fs::exists(fs::symlink_status(cfg.model_path, ec)) || fs::exists(cfg.model_path, ec);
}

std::string no_model_text(const DaemonConfig& cfg) {
    return "no model: " + how_to_add_a_model(cfg);
}

std::unique_ptr<ModelSlot> load_startup_model(const DaemonConfig& cfg) {
    if (!model_installed(cfg)) return std::make_unique<ModelSlot>(cfg.tracking);
    try {
        (void)tracker::load_bundle(cfg.model_path);
    } catch (const std::exception& e) {
        throw ConfigError(std::string("model.path: ") + e.what());
    }
    try {
        return std::make_unique<ModelSlot>(cfg.model_path.stem().string(), cfg.model_path, cfg.tracking);
    } catch (const std::exception& e) {
        throw ConfigError(std::string("tracker.init: ") + e.what());
    }
}

std::string model_line(const DaemonConfig& cfg, const tracker::ModelBundle& bundle) {
    return cfg.model_path.string() + " (" + bundle.name + ", " + std::to_string(bundle.views.size()) +
           " view(s), AUs " + bundle.aus + ")";
}

std::string_view check_outcome_name(CheckOutcome o) {
    switch (o) {
        case CheckOutcome::ok:
            return "OK";
        case CheckOutcome::failed:
            return "FAILED";
        case CheckOutcome::not_checked:
            return "NOT CHECKED";
        case CheckOutcome::note:
            return "NOTE";
        case CheckOutcome::warning:
            return "WARNING";
    }
    return "?";
}

DeviceProbes hal_probes() {
    return {camera_probe, gpio_probe, serial_probe};
}

std::vector<CheckLine> check_config(const DaemonConfig& cfg, const CheckOptions& options,
                                    const DeviceProbes& probes) {
    const board::BoardConfig& b = cfg.board;
    std::vector<CheckLine> lines;
    lines.push_back({"board", CheckOutcome::ok,
                     b.file().string() + " (unit " + cfg.unit + ", camera " + cfg.camera_backend + ", gpio " +
                         cfg.gpio_backend + ")"});
    lines.push_back(check_model(cfg));
    lines.push_back(probe("camera", options, [&] { return probes.camera(b); }));
    lines.push_back(probe("gpio", options, [&] { return probes.gpio(b); }));
    if (cfg.transports.modbus_rtu)
        lines.push_back(
            probe("rtu", options, [&] { return probes.serial(cfg.transports.modbus_rtu->device); }));
    lines.push_back(check_downstream(cfg));
    lines.push_back(check_control(cfg));
    lines.push_back({"sessions", CheckOutcome::ok, cfg.sessions_root.string()});
    return lines;
}

int print_check_report(const std::vector<CheckLine>& lines, const CheckOptions& options, std::FILE* out) {
    std::string failed, unchecked;
    std::fprintf(out, "facecapd: checking the configuration%s\n",
                 options.offline ? " (--offline: files only)" : "");
    for (const CheckLine& l : lines) {
        std::fprintf(out, "  %-10s %-11s %s\n", l.part.c_str(),
                     std::string(check_outcome_name(l.outcome)).c_str(), l.detail.c_str());
        if (l.outcome == CheckOutcome::failed) failed += (failed.empty() ? "" : ", ") + l.part;
        if (l.outcome == CheckOutcome::not_checked) unchecked += (unchecked.empty() ? "" : ", ") + l.part;
    }
    const std::string rest = unchecked.empty() ? "" : " (not checked: " + unchecked + ")";
    if (!failed.empty()) {
        std::fprintf(out, "facecapd: configuration FAILED: %s%s\n", failed.c_str(), rest.c_str());
        return kExitFailure;
    }
    std::fprintf(out, "facecapd: configuration OK%s\n", rest.c_str());
    return kExitOk;
}

}  // namespace facecap::daemon
