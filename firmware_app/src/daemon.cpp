// facecapd's set-up, main loop and shutdown.
#include "daemon.hpp"

#include <signal.h>
#include <time.h>

#include <cstdio>

#include "check_config.hpp"
#include "facecap/board/factory.hpp"
#include "facecap/hal/exit_code.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/session/recovery.hpp"
#include "frame_writers.hpp"
#include "log.hpp"
#include "notify.hpp"
#include "takes.hpp"

namespace facecap::daemon {

namespace fs = std::filesystem;

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

// Runs one start-up step; its failure becomes a StartupError "<part>: <reason>".
template <typename F>
auto startup_step(const std::string& part, F&& f) {
    try {
        return f();
    } catch (const std::exception& e) {
        throw StartupError(part + e.what());
    }
}

}  // namespace

// The main loop's timers (monotonic ns of the system clock) and flags.
struct Daemon::Loop {
    std::optional<std::chrono::microseconds> watchdog;
    std::int64_t next_watchdog = 0, next_status = 0, next_models = 0, shutdown_deadline = 0;
    std::array<std::uint64_t, 3> last_beats{};
    std::uint64_t takes_seen = 0;  // closed takes already followed by the retention pass
    bool shutting_down = false;
    bool exit_when_done = false;
    int exit_code = 0;
};

Daemon::Daemon(DaemonConfig config, std::unique_ptr<ModelSlot> model)
    : cfg_(std::move(config)), slot_(std::move(model)) {
    // Clocks: the system's, or a virtual one for the sim devices (timestamps at the configured rate).
    if (cfg_.virtual_time)
        virtual_clock_ = std::make_unique<hal::VirtualClock>(
            system_clock_.monotonic_ns(), system_clock_.realtime_ns() - system_clock_.monotonic_ns(), true);
    clock_ = virtual_clock_ ? static_cast<hal::Clock*>(virtual_clock_.get()) : &system_clock_;
    log_start();
    // Sessions a crash or power loss left open are closed before anything else.
    const auto recovered = session::recover_sessions(
        cfg_.sessions_root, [](std::string_view l) { log_line("recovery: " + std::string(l)); });
    log_line("recovery: " + std::to_string(recovered.size()) + " unclosed session(s) in " +
             cfg_.sessions_root.string() + " recovered");
    apply_retention(cfg_, log_line);
    open_devices();
    transports_ = startup_step("downstream: ", [this] { return make_transports(cfg_); });
    for (const auto& s : transports_.refs) log_line("transport " + s.name + ": " + s.sender->name());
    if (transports_.refs.empty()) log_line("no downstream transport enabled: packets go nowhere");
    build_pipeline();
    open_models();
    open_control();
}

Daemon::~Daemon() { shutdown(); }

void Daemon::shutdown() {
    socket_.reset();  // its thread calls the controller, pipeline and models: it goes before them
    if (control_server_) control_server_->stop();
    if (pipeline_) pipeline_->stop();
    transports_.stop();
}

void Daemon::log_start() const {
    const tracker::ModelBundle* bundle = slot_->startup_bundle();
    log_line("board " + cfg_.board.file().string() + ", unit " + cfg_.unit + ", model " +
             (bundle ? model_line(cfg_, *bundle) : "none (" + cfg_.model_path.string() + ": no such file)"));
    if (!bundle) {
        log_line(no_model_text(cfg_) + "; until then tracking takes are refused (training takes work)");
        return;
    }
    if (!cfg_.timecode_note.empty()) log_line(cfg_.timecode_note);
    if (!cfg_.tracking.smoothing) return;
    const std::vector<double> lag = slot_->output_lag_frames();
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "live output smoothed by a causal moving average: lag %.0f frames (rotation, translation), "
                  "%.0f (scale), %.0f (AUs); recorded rows are unsmoothed",
                  lag[0], lag[3], lag.size() > 6 ? lag[6] : 0.0);
    log_line(buf);
}

void Daemon::open_devices() {
    board::Devices d = startup_step("", [this] { return board::make_devices(cfg_.board, *clock_); });
    camera_ = std::move(d.camera);
    gpio_ = std::move(d.gpio);
    cam_ = camera_->config();
}

void Daemon::build_pipeline() {
    ControllerOptions co;
    co.sessions_root = cfg_.sessions_root;
    co.unit = cfg_.session_unit;
    co.min_free_bytes = cfg_.min_free_mib * 1024 * 1024;
    co.clock = clock_;
    co.log = log_line;
    co.tracking_problem = [this] { return slot_->has_model() ? std::string() : no_model_text(cfg_); };
    controller_ = std::make_unique<Controller>(co);

    PipelineOptions po;
    po.overflow = cfg_.replay ? FrameQueue::Overflow::Block : FrameQueue::Overflow::DropOldest;
    po.frame_queue_capacity = cfg_.frame_queue;
    po.latency_from_arrival = cfg_.replay;
    po.sessions_root = cfg_.sessions_root;
    po.info.unit = cfg_.session_unit;
    po.info.board = cfg_.board_name;
    po.info.model = cfg_.model_path.string();
    po.info.camera = cfg_.camera_keys;
    po.info.camera["configured"] = std::to_string(cam_.width) + "x" + std::to_string(cam_.height) + " @ " +
                                   std::to_string(cam_.fps) + " fps";
    po.info.camera["device"] = camera_->describe();
    po.info.camera["time"] = cfg_.virtual_time ? "virtual" : "system";
    po.info.sections = cfg_.manifest_sections;
    po.recorder.min_free_bytes = co.min_free_bytes;
    po.recorder.mono_clock = [c = clock_] { return c->monotonic_ns(); };
    po.recorder.real_clock = [c = clock_] { return c->realtime_ns(); };
    if (cfg_.record_frames != "none")
        po.frame_writer = [kind = cfg_.record_frames, cam = cam_] {
            return make_frame_writer(kind, cam.width, cam.height, cam.fps);
        };
    po.training_writer = [cam = cam_, root = cfg_.sessions_root, guard = co.min_free_bytes] {
        IndexedY4mWriter::Options o;
        o.width = cam.width;
        o.height = cam.height;
        o.fps = cam.fps;
        o.guard_root = root;
        o.min_free_bytes = guard;
        return std::make_shared<IndexedY4mWriter>(o);
    };
    po.long_press_ns = cfg_.long_press_ns;
    po.unit_id = cfg_.unit_id;
    po.schemas = transports_.schemas;
    po.schema.unit_id = cfg_.unit_id;
    po.schema.au_limit = cfg_.tracking.config.au_limit;
    po.schema.frame_rate = cam_.fps;
    po.schema.image_width = cam_.width;
    po.schema.image_height = cam_.height;
    po.schema.smoothing = cfg_.tracking.smoothing;
    po.schema.timecode_rate = to_string(cfg_.timecode_rate);
    po.schema.drop_frame = cfg_.timecode_rate.drop_frame;
    po.timecode_rate = cfg_.timecode_rate;
    po.timecode_offset_ns = cfg_.timecode_offset_ns;
    po.log = log_line;
    po.extra_summary = [] {
        return std::vector<std::pair<std::string, double>>{{"vm_hwm_kib", static_cast<double>(peak_resident_kib())}};
    };
    if (cfg_.points_dir && slot_->startup_bundle()) {
        error_ = std::make_unique<LandmarkErrorMeasure>(*slot_->startup_bundle(), *cfg_.points_dir);
        log_line("error measure against the ground truth in " + cfg_.points_dir->string());
    }
    pipeline_ = std::make_unique<Pipeline>(po, *camera_, *gpio_, *clock_, *controller_, *slot_, error_.get(),
                                           transports_.refs);
}

void Daemon::open_models() {
    ModelEntry startup;  // none when the unit started without a model
    if (slot_->startup_bundle()) {
        startup.name = cfg_.model_path.stem().string();
        startup.path = cfg_.model_path;
    }
    models_ = std::make_unique<ModelCatalog>(cfg_.models_dir, startup, *slot_);
    for (const auto& n : models_->refresh()) log_line("models: " + n);
    std::string list;
    for (const auto& n : models_->names()) list += (list.empty() ? "" : ", ") + n;
    log_line("models offered (" + cfg_.models_dir.string() + "): " + (list.empty() ? "none" : list) + "; active " +
             (slot_->has_model() ? slot_->active_name() : "none"));
}

// The command sources: Modbus control and the control socket, both with the commands of commands.cpp.
void Daemon::open_control() {
    const CommandTargets targets{*controller_, *models_, *pipeline_, *gpio_,
                                 dynamic_cast<hal::SimGpio*>(gpio_.get())};
    modbus_handler_ = std::make_unique<ModbusControl>(targets);
    if (cfg_.control) {
        control_server_ = startup_step("control server: ", [&] {
            downstream::ControlServerConfig sc = *cfg_.control;
            sc.schemas = transports_.schemas;
            return std::make_unique<downstream::ControlServer>(sc, *modbus_handler_);
        });
        control_server_->set_models(models_->names());
        downstream::StatusSnapshot first;
        first.active_model = models_->active_index();
        first.no_model = !slot_->has_model();
        control_server_->update_status(first);  // before the first client can read
        log_line("Modbus control server on " + cfg_.control->bind_address + ":" +
                 std::to_string(control_server_->port()));
    }
    if (cfg_.control_socket) {
        socket_ = startup_step("control socket: ", [&] { return std::make_unique<control::ControlSocket>(*cfg_.control_socket); });
        const std::string commands = register_socket_commands(*socket_, targets);
        log_line("control socket " + socket_->path().string() + ": " + commands);
    }
}

int Daemon::run() {
    startup_step("camera: ", [this] { pipeline_->start(); });
    Loop loop;
    loop.exit_when_done = cfg_.finite_source || !cfg_.script.empty();
    loop.watchdog = watchdog_interval();
    loop.last_beats = pipeline_->heartbeats();
    notify_ready(std::string(slot_->has_model() ? "idle, " : "idle, no model, ") + camera_->describe());
    log_line("ready: camera " + camera_->describe() + " " + std::to_string(cam_.width) + "x" +
             std::to_string(cam_.height) + " @ " + std::to_string(cam_.fps) + " fps" +
             (cfg_.virtual_time ? " (virtual time)" : "") + (cfg_.replay ? ", lossless replay" : ""));
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    for (;;) {
        timespec wait{0, 100'000'000};
        if (!tick(loop, sigtimedwait(&signals, nullptr, &wait))) break;
    }
    shutdown();
    log_line("stopped after " + std::to_string(pipeline_->takes_closed()) + " take(s); peak resident memory " +
             std::to_string(peak_resident_kib()) + " KiB");
    return loop.exit_code;
}

// One pass of the main loop after a signal (or none); false when the loop ends.
bool Daemon::tick(Loop& loop, int sig) {
    const std::int64_t now = system_clock_.monotonic_ns();
    if (sig == SIGINT || sig == SIGTERM) {
        if (loop.shutting_down) {
            log_line("second signal: stopping now (an open take is closed as it is)");
            return false;
        }
        loop.shutting_down = true;
        loop.shutdown_deadline = now + 15 * kSecond;
        notify_stopping();
        log_line(std::string("signal ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") + ": ending the session");
        if (controller_->session_open()) controller_->control_stop("signal");
    }
    if (control_server_ && now >= loop.next_models) {
        // Models deployed while running show up within 2 s.
        for (const auto& n : models_->refresh()) log_line("models: " + n);
        control_server_->set_models(models_->names());
        loop.next_models = now + 2 * kSecond;
    }
    if (control_server_ && now >= loop.next_status) {
        downstream::StatusSnapshot s = pipeline_->status();
        s.active_model = models_->active_index();
        s.no_model = !slot_->has_model();
        control_server_->update_status(s);
        loop.next_status = now + kSecond / 10;
    }
    if (const std::uint64_t closed = pipeline_->takes_closed(); closed != loop.takes_seen) {
        loop.takes_seen = closed;  // a take just closed: make room for the next one
        apply_retention(cfg_, log_line);
    }
    if (loop.watchdog && now >= loop.next_watchdog) {
        // Fed only while every pipeline thread is alive (their loops run at least every 100 ms).
        const auto beats = pipeline_->heartbeats();
        bool alive = true;
        for (std::size_t i = 0; i < beats.size(); ++i) alive = alive && beats[i] != loop.last_beats[i];
        if (alive) notify_watchdog();
        loop.last_beats = beats;
        loop.next_watchdog = now + std::chrono::duration_cast<std::chrono::nanoseconds>(*loop.watchdog).count() / 2;
    }
    const bool settled = !controller_->session_open() && !controller_->has_pending();
    if (loop.shutting_down) {
        if (settled) return false;
        if (now < loop.shutdown_deadline) return true;
        log_line("the take did not close within 15 s: stopping anyway");
        return false;
    }
    return !(loop.exit_when_done && settled && host_sim_done(loop.exit_code));
}

// A host-sim run ends once its script or finite source is done and the controller rests.
bool Daemon::host_sim_done(int& exit_code) const {
    const bool script_done = !cfg_.script.empty() && pipeline_->script_presses() >= cfg_.script.size();
    const bool source_done = cfg_.finite_source && pipeline_->camera_ended();
    const session::SessionState st = controller_->state();
    if (!(script_done || source_done) || (st != session::SessionState::Idle && st != session::SessionState::Error))
        return false;
    log_line(std::string(script_done ? "the sim script is done" : "the sim camera reached its end") + ", state " +
             std::string(session::to_string(st)) + ": exiting");
    if (st == session::SessionState::Error) exit_code = kExitFailure;  // a runtime error (exit_code.hpp)
    return true;
}

int run_daemon(const DaemonArgs& args) {
    DaemonConfig cfg;
    std::unique_ptr<ModelSlot> slot;
    try {
        cfg = resolve_config(args);
        if (args.list_sessions) return print_takes(cfg, stdout);
        if (args.mark_fetched) return mark_fetched_command(cfg, *args.mark_fetched);
        if (args.check_config) {
            const CheckOptions options{args.offline};
            return print_check_report(check_config(cfg, options, hal_probes()), options, stdout);
        }
        slot = load_startup_model(cfg);
    } catch (const ConfigError& e) {
        log_line(std::string("configuration error: ") + e.what());
        return kExitFailure;
    }
    try {
        Daemon daemon(std::move(cfg), std::move(slot));
        return daemon.run();
    } catch (const StartupError& e) {
        log_line(std::string("start-up error: ") + e.what());
        return kExitFailure;
    }
}

}  // namespace facecap::daemon
