// facecapd's set-up, main loop and shutdown.
#include "daemon.hpp"

#include <arpa/inet.h>
#include <signal.h>
#include <time.h>

#include <cctype>
#include <cstdio>
#include <memory>
#include <mutex>
#include <set>
#include <system_error>

#include "controller.hpp"
#include "facecap/board/factory.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/modbus_client.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "facecap/downstream/udp_sender.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/hal/control_socket.hpp"
#include "facecap/session/recovery.hpp"
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/warp.hpp"
#include "frame_writers.hpp"
#include "model_store.hpp"
#include "notify.hpp"
#include "pipeline.hpp"

namespace facecap::daemon {

namespace fs = std::filesystem;

namespace {

std::mutex g_log_mu;

void log_line(const std::string& line) {
    std::lock_guard lock(g_log_mu);
    std::fprintf(stderr, "facecapd: %s\n", line.c_str());
    std::fflush(stderr);
}

std::int64_t steady_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The models offered for selection: the start-up model plus <models.dir>/*.fcm, rescanned on request.
class ModelCatalog {
  public:
    ModelCatalog(fs::path dir, ModelEntry startup, ModelSlot& slot) : dir_(std::move(dir)), startup_(std::move(startup)), slot_(slot) {}

    // Rescans the folder; returns the notes (files not offered) that are new since the last scan.
    std::vector<std::string> refresh() {
        std::vector<std::string> notes;
        std::vector<ModelEntry> found = list_models(dir_, notes, downstream::status_reg::kMaxModels);
        std::error_code ec;
        bool startup_listed = false;
        for (const auto& m : found)
            if (fs::equivalent(m.path, startup_.path, ec)) startup_listed = true;
        if (!startup_listed) {
            found.erase(std::remove_if(found.begin(), found.end(),
                                       [&](const ModelEntry& m) { return m.name == startup_.name; }),
                        found.end());
            found.insert(found.begin(), startup_);
            if (found.size() > static_cast<std::size_t>(downstream::status_reg::kMaxModels)) found.pop_back();
        }
        std::lock_guard lock(mu_);
        entries_ = std::move(found);
        std::vector<std::string> fresh;
        for (auto& n : notes)
            if (seen_notes_.insert(n).second) fresh.push_back(n);
        return fresh;
    }
    std::vector<ModelEntry> entries() const {
        std::lock_guard lock(mu_);
        return entries_;
    }
    std::vector<std::string> names() const {
        std::vector<std::string> out;
        for (const auto& e : entries()) out.push_back(e.name);
        return out;
    }
    int active_index() const {
        const std::string active = slot_.active_name();
        const auto e = entries();
        for (std::size_t i = 0; i < e.size(); ++i)
            if (e[i].name == active) return static_cast<int>(i);
        return -1;
    }
    // "" on success; else the reason (bad name, unknown model, a bundle that does not load).
    std::string select(const std::string& name) {
        if (std::string why = model_name_problem(name); !why.empty()) return why;
        refresh();
        for (const auto& e : entries())
            if (e.name == name) return slot_.select(e.name, e.path);
        return "no model '" + name + "' in " + dir_.string() + " (see `models`)";
    }
    std::string select_index(int index) {
        const auto e = entries();
        if (index < 0 || static_cast<std::size_t>(index) >= e.size()) return "model index " + std::to_string(index) + " is not offered";
        return slot_.select(e[static_cast<std::size_t>(index)].name, e[static_cast<std::size_t>(index)].path);
    }
    const fs::path& dir() const { return dir_; }

  private:
    fs::path dir_;
    ModelEntry startup_;
    ModelSlot& slot_;
    mutable std::mutex mu_;
    std::vector<ModelEntry> entries_;
    std::set<std::string> seen_notes_;
};

class ModbusControl final : public downstream::ControlHandler {
  public:
    ModbusControl(Controller& c, ModelCatalog& models) : c_(c), models_(models) {}
    bool on_start() override { return c_.control_start("modbus"); }
    bool on_stop() override { return c_.control_stop("modbus"); }
    bool on_start_training() override { return c_.control_start_training("modbus"); }
    bool on_metadata(const std::string& scene, const std::string& take, const std::string& actor) override {
        c_.set_take({scene, take, actor}, "modbus");
        return true;
    }
    // Loads and validates the model on this (the server's) thread; it is used from the next tracking take.
    bool on_select_model(int index) override {
        const std::string why = models_.select_index(index);
        log_line(why.empty() ? "select model " + std::to_string(index) + " from modbus: " + models_.names()[static_cast<std::size_t>(index)] + " (used from the next take)"
                             : "select model " + std::to_string(index) + " from modbus refused: " + why);
        return why.empty();
    }

  private:
    Controller& c_;
    ModelCatalog& models_;
};

tracker::TrackerKind tracker_kind(const board::BoardConfig& b) {
    const std::string& warp = b.text("tracker.warp");
    return warp == "float" ? tracker::TrackerKind::Float : tracker::TrackerKind::Fixed;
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
        c.sessions_root = args.sessions ? *args.sessions : fs::path(b.text("sessions.dir"));
        c.model_path = b.text("model.path");
        c.unit = b.text("unit.id");
        c.session_unit = session_unit_name(c.unit);
        c.unit_id = numeric_unit_id(c.unit);
        c.record_frames = b.text("record.frames");

        c.tracking.kind = tracker_kind(b);
        if (b.text("tracker.warp") == "neon" && !tracker::warp_kernel_available(tracker::WarpKernel::Neon))
            throw ConfigError(b.file().string() + ": tracker.warp: neon is not available on this CPU");
        c.tracking.config.max_iterations = static_cast<int>(b.integer("tracker.max_iterations"));
        c.tracking.config.au_limit = b.number("tracker.au_limit");
        c.tracking.smoothing = b.text("tracker.smoothing") == "causal";
        if (b.has("tracker.lost_residual")) c.tracking.lost_residual = b.number("tracker.lost_residual");
        c.tracking.init = args.init ? *args.init : b.text("tracker.init");
        if (c.tracking.init != "auto" && c.tracking.init != "mean" && c.tracking.init.rfind("gsa:", 0) != 0)
            throw ConfigError(std::string(args.init ? "--init" : b.file().string() + ": tracker.init") + ": '" +
                              c.tracking.init + "': expected auto, mean or gsa:FILE");
        c.min_free_mib = args.min_free_mib ? *args.min_free_mib : static_cast<std::uint64_t>(b.integer("sessions.min_free_mib"));
        c.models_dir = b.text("models.dir");
        c.long_press_ns = b.integer("gpio.button.long_press_ms") * 1'000'000;

        c.sim_camera = b.text("camera.backend") == "sim";
        c.sim_gpio = b.text("gpio.backend") == "sim";
        if (c.sim_camera) {
            c.finite_source = !b.boolean("camera.sim.loop");
            c.replay = args.virtual_time || b.text("camera.sim.pacing") == "asfast";
            if (b.text("camera.sim.source") == "synthetic")
                throw ConfigError(
                    b.file().string() +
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
        }
        make_frame_writer(c.record_frames, 16, 16, 1);  // validates the choice
    } catch (const board::BoardError& e) {
        throw ConfigError(e.what());
    } catch (const std::invalid_argument& e) {
        throw ConfigError(b.file().string() + ": " + e.what());
    }
    if (c.sessions_root.empty()) throw ConfigError(b.file().string() + ": sessions.dir: empty");
    return c;
}

int run_daemon(const DaemonArgs& args) {
    DaemonConfig cfg;
    std::unique_ptr<ModelSlot> stage;
    try {
        cfg = resolve_config(args);
        try {
            (void)tracker::load_bundle(cfg.model_path);
        } catch (const std::exception& e) {
            throw ConfigError(std::string("model.path: ") + e.what());
        }
        try {
            stage = std::make_unique<ModelSlot>(cfg.model_path.stem().string(), cfg.model_path, cfg.tracking);
        } catch (const std::exception& e) {
            throw ConfigError(std::string("tracker.init: ") + e.what());
        }
    } catch (const ConfigError& e) {
        log_line(std::string("configuration error: ") + e.what());
        return 1;
    }
    const tracker::ModelBundle& bundle = stage->startup_bundle();
    const std::string model_line = cfg.model_path.string() + " (" + bundle.name + ", " +
                                   std::to_string(bundle.views.size()) + " view(s), AUs " + bundle.aus + ")";
    if (args.check_config) {
        std::printf(
            "facecapd: configuration OK\n  board    %s (unit %s, camera %s, gpio %s)\n  model    %s\n"
            "  sessions %s\n",
            cfg.board.file().string().c_str(), cfg.unit.c_str(), cfg.board.text("camera.backend").c_str(),
            cfg.board.text("gpio.backend").c_str(), model_line.c_str(), cfg.sessions_root.string().c_str());
        return 0;
    }

    // Clocks: the system's, or a virtual one for the sim devices (timestamps at the configured rate).
    hal::SystemClock system_clock;
    std::unique_ptr<hal::VirtualClock> virtual_clock;
    if (args.virtual_time)
        virtual_clock = std::make_unique<hal::VirtualClock>(
            system_clock.monotonic_ns(), system_clock.realtime_ns() - system_clock.monotonic_ns(), true);
    hal::Clock& clock = virtual_clock ? static_cast<hal::Clock&>(*virtual_clock) : system_clock;

    log_line("board " + cfg.board.file().string() + ", unit " + cfg.unit + ", model " + model_line);
    if (cfg.tracking.smoothing) {
        const std::vector<double> lag = stage->output_lag_frames();
        char buf[200];
        std::snprintf(
            buf, sizeof buf,
            "live output smoothed by a causal moving average: lag %.0f frames (rotation, translation), "
            "%.0f (scale), %.0f (AUs); recorded rows are unsmoothed",
            lag[0], lag[3], lag.size() > 6 ? lag[6] : 0.0);
        log_line(buf);
    }

    // Sessions a crash or power loss left open are closed before anything else.
    const auto recovered = session::recover_sessions(
        cfg.sessions_root, [](std::string_view l) { log_line("recovery: " + std::string(l)); });
    log_line("recovery: " + std::to_string(recovered.size()) + " unclosed session(s) in " +
             cfg.sessions_root.string() + " recovered");

    std::unique_ptr<hal::Camera> camera;
    std::unique_ptr<hal::Gpio> gpio;
    try {
        camera = board::make_camera(cfg.board, clock);
        gpio = board::make_gpio(cfg.board, clock);
    } catch (const std::exception& e) {
        log_line(std::string("start-up error: ") + e.what());
        return 1;
    }
    const hal::CameraConfig cam = camera->config();

    // Transports, each on its own sender thread.
    std::vector<std::unique_ptr<downstream::SenderThread>> senders;
    std::vector<SenderRef> sender_refs;
    // Lossless replay runs faster than real time: the TCP and UDP senders then wait (bounded) for room rather
    // than drop, as the frame queue does; RTU keeps its rate rule (it sends the newest by design).
    downstream::SenderConfig unpaced;
    if (cfg.replay) unpaced.full_wait = std::chrono::milliseconds(1000);
    try {
        const board::BoardConfig& b = cfg.board;
        if (b.boolean("downstream.modbus.enabled")) {
            downstream::ModbusTcpConfig m;
            m.host = b.text("downstream.modbus.host");
            m.port = static_cast<int>(b.integer("downstream.modbus.port"));
            m.unit_id = static_cast<int>(b.integer("downstream.modbus.unit_id"));
            m.base_register = static_cast<int>(b.integer("downstream.modbus.base"));
            m.response_timeout = std::chrono::milliseconds(b.integer("downstream.modbus.timeout_ms"));
            senders.push_back(
                std::make_unique<downstream::SenderThread>(std::make_unique<downstream::ModbusTcpClient>(m), unpaced));
            sender_refs.push_back({"modbus_tcp", senders.back().get()});
        }
        if (b.boolean("downstream.rtu.enabled")) {
            downstream::ModbusRtuConfig r;
            r.device = b.text("downstream.rtu.device");
            r.baud = static_cast<int>(b.integer("downstream.rtu.baud"));
            const std::string& parity = b.text("downstream.rtu.parity");
            r.parity = parity == "even" ? 'E' : parity == "odd" ? 'O' : 'N';
            r.stop_bits = parity == "none" ? 2 : 1;
            downstream::SenderConfig sc;
            sc.max_rate_hz = b.number("downstream.rtu.rate_hz");
            senders.push_back(std::make_unique<downstream::SenderThread>(
                std::make_unique<downstream::ModbusRtuClient>(r), sc));
            sender_refs.push_back({"modbus_rtu", senders.back().get()});
        }
        if (b.boolean("downstream.udp.enabled")) {
            downstream::UdpConfig u;
            u.host = b.text("downstream.udp.host");
            u.port = static_cast<int>(b.integer("downstream.udp.port"));
            senders.push_back(
                std::make_unique<downstream::SenderThread>(std::make_unique<downstream::UdpSender>(u), unpaced));
            sender_refs.push_back({"udp", senders.back().get()});
        }
    } catch (const std::exception& e) {
        log_line(std::string("start-up error: downstream: ") + e.what());
        return 1;
    }
    for (const auto& s : sender_refs) log_line("transport " + s.name + ": " + s.sender->name());
    if (sender_refs.empty()) log_line("no downstream transport enabled: packets go nowhere");

    ControllerOptions co;
    co.sessions_root = cfg.sessions_root;
    co.unit = cfg.session_unit;
    co.min_free_bytes = cfg.min_free_mib * 1024 * 1024;
    co.clock = &clock;
    co.log = log_line;
    Controller controller(co);

    // The pipeline.
    PipelineOptions po;
    po.overflow = cfg.replay ? FrameQueue::Overflow::Block : FrameQueue::Overflow::DropOldest;
    po.frame_queue_capacity = args.frame_queue;
    po.latency_from_arrival = cfg.replay;
    po.sessions_root = cfg.sessions_root;
    po.info.unit = cfg.session_unit;
    po.info.board = cfg.board.file().stem().string();
    po.info.model = cfg.model_path.string();
    for (const auto& [k, v] : cfg.board.entries())
        if (k.rfind("camera.", 0) == 0) po.info.camera[k.substr(7)] = v;
    po.info.camera["configured"] = std::to_string(cam.width) + "x" + std::to_string(cam.height) + " @ " +
                                   std::to_string(cam.fps) + " fps";
    po.info.camera["device"] = camera->describe();
    po.info.camera["time"] = args.virtual_time ? "virtual" : "system";
    po.recorder.min_free_bytes = co.min_free_bytes;
    po.recorder.mono_clock = [&clock] { return clock.monotonic_ns(); };
    po.recorder.real_clock = [&clock] { return clock.realtime_ns(); };
    if (cfg.record_frames != "none") {
        const std::string kind = cfg.record_frames;
        po.frame_writer = [kind, cam] { return make_frame_writer(kind, cam.width, cam.height, cam.fps); };
    }
    po.training_writer = [cam, root = cfg.sessions_root, guard = co.min_free_bytes] {
        TrainingFrameWriter::Options o;
        o.width = cam.width;
        o.height = cam.height;
        o.fps = cam.fps;
        o.guard_root = root;
        o.min_free_bytes = guard;
        return std::make_shared<TrainingFrameWriter>(o);
    };
    po.long_press_ns = cfg.long_press_ns;
    po.unit_id = cfg.unit_id;
    po.log = log_line;
    po.extra_summary = [] {
        return std::vector<std::pair<std::string, double>>{
            {"vm_hwm_kib", static_cast<double>(peak_resident_kib())}};
    };
    std::unique_ptr<LandmarkErrorMeasure> error;
    if (cfg.points_dir) {
        error = std::make_unique<LandmarkErrorMeasure>(bundle, *cfg.points_dir);
        log_line("error measure against the ground truth in " + cfg.points_dir->string());
    }
    Pipeline pipeline(po, *camera, *gpio, clock, controller, *stage, error.get(), sender_refs);

    // The model store: the start-up model and <models.dir>/*.fcm.
    ModelEntry startup_model;
    startup_model.name = cfg.model_path.stem().string();
    startup_model.path = cfg.model_path;
    ModelCatalog models(cfg.models_dir, startup_model, *stage);
    for (const auto& n : models.refresh()) log_line("models: " + n);
    {
        std::string list;
        for (const auto& n : models.names()) list += (list.empty() ? "" : ", ") + n;
        log_line("models offered (" + cfg.models_dir.string() + "): " + list + "; active " + stage->active_name());
    }

    // Modbus status and control.
    ModbusControl modbus_handler(controller, models);
    std::unique_ptr<downstream::ControlServer> control;
    if (cfg.board.boolean("control.modbus.enabled")) {
        try {
            downstream::ControlServerConfig sc;
            sc.bind_address = cfg.board.text("control.modbus.bind");
            sc.port = static_cast<int>(cfg.board.integer("control.modbus.port"));
            if (cfg.board.has("control.modbus.allow")) sc.allow_list = cfg.board.strings("control.modbus.allow");
            sc.unit_id = cfg.unit_id;
            control = std::make_unique<downstream::ControlServer>(sc, modbus_handler);
            control->set_models(models.names());
            downstream::StatusSnapshot first;
            first.active_model = models.active_index();
            control->update_status(first);  // before the first client can read
            log_line("Modbus control server on " + sc.bind_address + ":" + std::to_string(control->port()));
        } catch (const std::exception& e) {
            log_line(std::string("start-up error: control server: ") + e.what());
            return 1;
        }
    }

    // Control socket commands (sim GPIO with a socket).
    if (hal::ControlSocket* sock = gpio->control_socket()) {
        sock->add_command("take", [&controller](std::string_view a) {
            try {
                const session::TakeMetadata t = parse_take_arguments(a, controller.next_take());
                controller.set_take(t, "socket");
                return "ok scene=\"" + t.scene + "\" take=\"" + t.take + "\" actor=\"" + t.actor + "\"";
            } catch (const std::invalid_argument& e) {
                return std::string("error ") + e.what();
            }
        });
        sock->add_command("start", [&controller](std::string_view) {
            return controller.control_start("socket") ? std::string("ok")
                                                      : "refused " + controller.status_line();
        });
        sock->add_command("stop", [&controller](std::string_view) {
            return controller.control_stop("socket") ? std::string("ok")
                                                     : "refused " + controller.status_line();
        });
        sock->add_command("clear-error", [&controller](std::string_view) {
            return controller.clear_error("socket") ? std::string("ok")
                                                    : "refused " + controller.status_line();
        });
        sock->add_command("train-take", [&controller](std::string_view a) {
            std::string v(a);
            while (!v.empty() && v.back() == ' ') v.pop_back();
            while (!v.empty() && v.front() == ' ') v.erase(v.begin());
            if (v == "start")
                return controller.control_start_training("socket") ? std::string("ok")
                                                                    : "refused " + controller.status_line();
            if (v == "stop") {
                if (!controller.training_take() || !controller.session_open())
                    return "refused no training take running: " + controller.status_line();
                return controller.control_stop("socket") ? std::string("ok") : "refused " + controller.status_line();
            }
            return std::string("error train-take: expected start or stop, got '") + v + "'";
        });
        sock->add_command("models", [&models, &stage](std::string_view) {
            models.refresh();
            std::string out = "ok active=" + stage->active_name();
            for (const auto& e : models.entries()) {
                out += " " + e.name;
            }
            return out;
        });
        sock->add_command("select-model", [&models, &stage](std::string_view a) {
            std::string v(a);
            while (!v.empty() && v.back() == ' ') v.pop_back();
            while (!v.empty() && v.front() == ' ') v.erase(v.begin());
            const std::string why = models.select(v);
            if (!why.empty()) {
                log_line("select-model from socket refused: " + why);
                return "error " + why;
            }
            log_line("select-model from socket: " + v + " (used from the next take)");
            return "ok active=" + stage->active_name() + " (from the next take)";
        });
        sock->add_command("state", [&controller, &pipeline](std::string_view) {
            const downstream::StatusSnapshot s = pipeline.status();
            return controller.status_line() + " frames_tracked=" + std::to_string(s.frames_tracked) +
                   " frames_dropped=" + std::to_string(s.frames_dropped);
        });
        log_line("control socket " + sock->path().string() +
                 ": press, hold, status, take, start, stop, train-take, models, select-model, clear-error, state");
    }

    try {
        pipeline.start();
    } catch (const std::exception& e) {
        log_line(std::string("start-up error: camera: ") + e.what());
        return 1;
    }
    const bool exit_when_done = cfg.finite_source || !cfg.script.empty();
    notify_ready("idle, " + camera->describe());
    log_line("ready: camera " + camera->describe() + " " + std::to_string(cam.width) + "x" +
             std::to_string(cam.height) + " @ " + std::to_string(cam.fps) + " fps" +
             (args.virtual_time ? " (virtual time)" : "") + (cfg.replay ? ", lossless replay" : ""));

    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    const std::optional<std::chrono::microseconds> wd = watchdog_interval();
    std::int64_t next_watchdog = 0, next_status = 0, next_models = 0, shutdown_deadline = 0;
    auto last_beats = pipeline.heartbeats();
    bool shutting_down = false;
    int exit_code = 0;
    for (;;) {
        timespec wait{0, 100'000'000};
        const int sig = sigtimedwait(&signals, nullptr, &wait);
        const std::int64_t now = steady_ns();
        if (sig == SIGINT || sig == SIGTERM) {
            if (shutting_down) {
                log_line("second signal: stopping now (an open take is closed as it is)");
                break;
            }
            shutting_down = true;
            shutdown_deadline = now + 15'000'000'000LL;
            notify_stopping();
            log_line(std::string("signal ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                     ": ending the session");
            if (controller.session_open()) controller.control_stop("signal");
        }
        if (control && now >= next_models) {
            // Models deployed while running show up within 2 s.
            for (const auto& n : models.refresh()) log_line("models: " + n);
            control->set_models(models.names());
            next_models = now + 2'000'000'000LL;
        }
        if (control && now >= next_status) {
            downstream::StatusSnapshot s = pipeline.status();
            s.active_model = models.active_index();
            control->update_status(s);
            next_status = now + 100'000'000;
        }
        if (wd && now >= next_watchdog) {
            // Fed only while every pipeline thread is alive (their loops run at least every 100 ms).
            const auto beats = pipeline.heartbeats();
            bool alive = true;
            for (std::size_t i = 0; i < beats.size(); ++i) alive = alive && beats[i] != last_beats[i];
            if (alive) notify_watchdog();
            last_beats = beats;
            next_watchdog = now + std::chrono::duration_cast<std::chrono::nanoseconds>(*wd).count() / 2;
        }
        const bool settled = !controller.session_open() && !controller.has_pending();
        if (shutting_down) {
            if (settled) break;
            if (now >= shutdown_deadline) {
                log_line("the take did not close within 15 s: stopping anyway");
                break;
            }
            continue;
        }
        if (exit_when_done && settled) {
            const bool script_done = !cfg.script.empty() && pipeline.script_presses() >= cfg.script.size();
            const bool source_done = cfg.finite_source && pipeline.camera_ended();
            const session::SessionState st = controller.state();
            if ((script_done || source_done) &&
                (st == session::SessionState::Idle || st == session::SessionState::Error)) {
                log_line(
                    std::string(script_done ? "the sim script is done" : "the sim camera reached its end") +
                    ", state " + std::string(session::to_string(st)) + ": exiting");
                if (st == session::SessionState::Error) exit_code = 2;
                break;
            }
        }
    }
    pipeline.stop();
    for (auto& s : senders) s->stop();
    if (control) control->stop();
    log_line("stopped after " + std::to_string(pipeline.takes_closed()) + " take(s); peak resident memory " +
             std::to_string(peak_resident_kib()) + " KiB");
    return exit_code;
}

}  // namespace facecap::daemon
