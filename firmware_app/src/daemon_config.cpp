// The board file and command line read once into DaemonConfig.
#include "daemon_config.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <system_error>

#include "facecap/board/calibration.hpp"
#include "facecap/tracker/init_spec.hpp"
#include "facecap/tracker/warp.hpp"
#include "frame_writers.hpp"

namespace facecap::daemon {

namespace fs = std::filesystem;

namespace {

void read_identity(const DaemonArgs& args, const board::BoardConfig& b, DaemonConfig& c) {
    c.board_name = b.file().stem().string();
    c.camera_backend = b.text("camera.backend");
    c.gpio_backend = b.text("gpio.backend");
    for (const auto& [k, v] : b.entries())
        if (k.rfind("camera.", 0) == 0) c.camera_keys[k.substr(7)] = v;
    c.sessions_root = args.sessions ? *args.sessions : fs::path(b.text("sessions.dir"));
    c.model_path = b.text("model.path");
    c.unit = b.text("unit.id");
    c.session_unit = session_unit_name(c.unit);
    c.unit_id = numeric_unit_id(c.unit);
    c.record_frames = b.text("record.frames");
    c.min_free_mib = args.min_free_mib ? *args.min_free_mib : static_cast<std::uint64_t>(b.integer("sessions.min_free_mib"));
    c.keep_free_mib = static_cast<std::uint64_t>(b.integer("sessions.keep_free_mib"));
    c.prune_unfetched = b.boolean("sessions.prune_unfetched");
    c.models_dir = b.text("models.dir");
    c.long_press_ns = b.integer("gpio.button.long_press_ms") * 1'000'000;
    c.virtual_time = args.virtual_time;
    c.frame_queue = args.frame_queue;
    make_frame_writer(c.record_frames, 16, 16, 1);  // validates the choice
}

void read_tracking(const DaemonArgs& args, const board::BoardConfig& b, TrackingOptions& t) {
    const std::string& warp = b.text("tracker.warp");
    t.kind = warp == "float" ? tracker::TrackerKind::Float : tracker::TrackerKind::Fixed;
    if (warp == "neon" && !tracker::warp_kernel_available(tracker::WarpKernel::Neon))
        throw ConfigError(b.file().string() + ": tracker.warp: neon is not available on this CPU");
    t.config.max_iterations = static_cast<int>(b.integer("tracker.max_iterations"));
    t.config.au_limit = b.number("tracker.au_limit");
    t.smoothing = b.text("tracker.smoothing") == "causal";
    if (b.has("tracker.lost_residual")) t.lost_residual = b.number("tracker.lost_residual");
    const auto init = tracker::parse_init_spec(args.init ? *args.init : b.text("tracker.init"), false);
    if (!init)
        throw ConfigError(std::string(args.init ? "--init" : b.file().string() + ": tracker.init") + ": " +
                          init.error());
    t.init = *init;
}

void read_sim(const DaemonArgs& args, const board::BoardConfig& b, DaemonConfig& c) {
    c.sim_camera = c.camera_backend == "sim";
    c.sim_gpio = c.gpio_backend == "sim";
    if (c.sim_camera) {
        c.finite_source = !b.boolean("camera.sim.loop");
        c.replay = args.virtual_time || b.text("camera.sim.pacing") == "asfast";
        if (b.text("camera.sim.source") == "synthetic")
            throw ConfigError(b.file().string() +
                              ": camera.sim.source: synthetic frames are not supported by facecapd (use path)");
        const fs::path sim = b.text("camera.sim.path");
        std::error_code ec;
        if (!fs::exists(sim, ec))
            throw ConfigError(b.file().string() + ": camera.sim.path: " + sim.string() +
                              ": no such file or directory");
        const fs::path points = (fs::is_directory(sim, ec) ? sim : sim.parent_path()) / ".." / "points";
        if (fs::is_directory(points, ec)) c.points_dir = fs::weakly_canonical(points, ec);
    } else if (args.virtual_time) {
        throw ConfigError("--virtual-time needs the sim camera (camera.backend: sim)");
    }
    if (c.sim_gpio) {
        try {
            c.script = hal::parse_gpio_script(b.text("gpio.sim.script"));
        } catch (const std::invalid_argument& e) {
            throw ConfigError(b.file().string() + ": gpio.sim.script: " + e.what());
        }
        const std::string socket = b.text_or("gpio.sim.socket", "");
        if (!socket.empty()) c.control_socket = fs::path(socket);
    }
}

// timecode.rate: auto takes camera.fps when it is one of the rates (within 0.01 %), else 25.
void read_timecode(const board::BoardConfig& b, DaemonConfig& c) {
    c.timecode_offset_ns = b.integer("timecode.offset_ms") * 1'000'000;
    const std::string& rate = b.text("timecode.rate");
    if (rate != "auto") {
        c.timecode_rate = *parse_timecode_rate(rate);  // the key's choices are the rates
        return;
    }
    const double fps = b.number("camera.fps");
    for (const char* r : {"24", "25", "30", "50", "60", "29.97", "59.94"}) {
        const TimecodeRate t = *parse_timecode_rate(r);
        if (std::abs(fps * t.den / t.num - 1.0) <= 1e-4) {
            c.timecode_rate = t;
            return;
        }
    }
    c.timecode_rate = *parse_timecode_rate("25");
    char text[32];
    std::snprintf(text, sizeof text, "%g", fps);
    c.timecode_note =
        std::string("timecode.rate auto: camera.fps ") + text +
        " is no timecode rate, so 25 (frames will be flagged repeated or skipped; set timecode.rate)";
}

TransportsConfig read_transports(const board::BoardConfig& b) {
    TransportsConfig t;
    t.packet_version = static_cast<int>(b.integer("downstream.packet_version"));
    if (b.boolean("downstream.modbus.enabled")) {
        downstream::ModbusTcpConfig& m = t.modbus_tcp.emplace();
        m.host = b.text("downstream.modbus.host");
        m.port = static_cast<int>(b.integer("downstream.modbus.port"));
        m.unit_id = static_cast<int>(b.integer("downstream.modbus.unit_id"));
        m.base_register = static_cast<int>(b.integer("downstream.modbus.base"));
        m.response_timeout = std::chrono::milliseconds(b.integer("downstream.modbus.timeout_ms"));
    }
    if (b.boolean("downstream.rtu.enabled")) {
        downstream::ModbusRtuConfig& r = t.modbus_rtu.emplace();
        r.device = b.text("downstream.rtu.device");
        r.baud = static_cast<int>(b.integer("downstream.rtu.baud"));
        const std::string& parity = b.text("downstream.rtu.parity");
        r.parity = parity == "even" ? 'E' : parity == "odd" ? 'O' : 'N';
        r.stop_bits = parity == "none" ? 2 : 1;
        t.rtu_rate_hz = b.number("downstream.rtu.rate_hz");
    }
    if (b.boolean("downstream.udp.enabled")) {
        downstream::UdpConfig& u = t.udp.emplace();
        u.host = b.text("downstream.udp.host");
        u.port = static_cast<int>(b.integer("downstream.udp.port"));
    }
    return t;
}

std::optional<downstream::ControlServerConfig> read_control(const board::BoardConfig& b, std::uint16_t unit_id) {
    if (!b.boolean("control.modbus.enabled")) return std::nullopt;
    downstream::ControlServerConfig sc;
    sc.bind_address = b.text("control.modbus.bind");
    sc.port = static_cast<int>(b.integer("control.modbus.port"));
    sc.allow_list = b.strings("control.modbus.allow");  // loopback, private and link-local by default
    sc.unit_id = unit_id;
    return sc;
}

std::string exact_text(double v) {  // shortest round-trip text
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

std::string list_text(const double* v, std::size_t n) {
    std::string s = "[";
    for (std::size_t i = 0; i < n; ++i) s += (i ? ", " : "") + exact_text(v[i]);
    return s + "]";
}

// The calibration the camera undistorts with (frames are recorded after it), resolved from the file or keys.
ManifestValues calibration_section(const board::BoardConfig& b) {
    if (!b.boolean("calibration.enabled")) return {{"enabled", "false"}};
    const board::Calibration cal = board::calibration_from_board(b);
    return {{"enabled", "true"},
            {"image_width", std::to_string(cal.image_size.width)},
            {"image_height", std::to_string(cal.image_size.height)},
            {"fc", list_text(cal.fc.data(), cal.fc.size())},
            {"cc", list_text(cal.cc.data(), cal.cc.size())},
            {"alpha_c", exact_text(cal.alpha_c)},
            {"kc", list_text(cal.kc.data(), cal.kc.size())},
            {"applied", "frames are undistorted by the camera before tracking and recording"}};
}

std::vector<std::pair<std::string, ManifestValues>> manifest_sections(const DaemonConfig& c) {
    return {{"board_config", c.board.entries()},
            {"tracker", tracking_manifest(c.tracking)},
            {"calibration", calibration_section(c.board)}};
}

}  // namespace

std::string session_unit_name(const std::string& unit_id) {
    std::string s;
    for (char c : unit_id) {
        const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_';
        s += ok ? c : '_';
    }
    if (s.size() > 32) s.resize(32);
    if (s.empty()) s = "unit";
    return s;
}

std::uint16_t numeric_unit_id(const std::string& unit_id) {
    std::size_t i = unit_id.size();
    while (i > 0 && std::isdigit(static_cast<unsigned char>(unit_id[i - 1]))) --i;
    if (i == unit_id.size()) return 0;
    const std::string digits = unit_id.substr(i, 6);
    const unsigned long v = std::stoul(digits);
    return static_cast<std::uint16_t>(std::min<unsigned long>(v, 65535));
}

DaemonConfig resolve_config(const DaemonArgs& args) {
    DaemonConfig c;
    if (args.board_file.empty()) throw ConfigError("no board file (--board FILE)");
    try {
        c.board = board::load_board(args.board_file, args.overrides);
    } catch (const board::BoardError& e) {
        throw ConfigError(e.what());
    }
    const board::BoardConfig& b = c.board;
    try {
        read_identity(args, b, c);
        read_tracking(args, b, c.tracking);
        read_sim(args, b, c);
        read_timecode(b, c);
        c.transports = read_transports(b);
        c.control = read_control(b, c.unit_id);
        c.manifest_sections = manifest_sections(c);
    } catch (const board::BoardError& e) {
        throw ConfigError(e.what());
    } catch (const std::invalid_argument& e) {
        throw ConfigError(b.file().string() + ": " + e.what());
    }
    if (c.sessions_root.empty()) throw ConfigError(b.file().string() + ": sessions.dir: empty");
    return c;
}

}  // namespace facecap::daemon
