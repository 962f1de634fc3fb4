// facecapd's composition root: the Daemon builds every object of a run in dependency order, runs the main
// loop (signals, status, watchdog, the end of a host-sim run) and takes it all down in reverse order.
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "commands.hpp"
#include "controller.hpp"
#include "daemon_config.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/control/control_socket.hpp"
#include "facecap/hal/gpio.hpp"
#include "model_store.hpp"
#include "pipeline.hpp"
#include "tracking_stage.hpp"
#include "transports.hpp"

namespace facecap::daemon {

// A device, transport or server that cannot be opened; what() names the part and the reason.
class StartupError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

class Daemon {
  public:
    // Builds the clock, devices, transports, controller, pipeline, model catalog, Modbus control server and
    // control socket, in that order, and recovers sessions left open. `model` is the start-up model (built
    // by run_daemon, which reports its problems as configuration errors). Throws StartupError.
    Daemon(DaemonConfig config, std::unique_ptr<ModelSlot> model);
    // shutdown(), then the members go in reverse order of construction.
    ~Daemon();
    Daemon(const Daemon&) = delete;
    Daemon& operator=(const Daemon&) = delete;

    // Starts the pipeline and runs until SIGINT/SIGTERM (the open take is closed first) or the end of a
    // host-sim run. Returns the exit code (0; 2 for a host-sim run that ended in the error state). Throws
    // StartupError when the camera cannot start.
    int run();
    // Stops the command sources first (control socket, then Modbus control), then the pipeline, then the
    // transports. Idempotent.
    void shutdown();

  private:
    struct Loop;  // the main loop's timers and flags
    void log_start() const;
    void open_devices();
    void build_pipeline();
    void open_models();
    void open_control();
    bool tick(Loop& loop, int signal);
    bool host_sim_done(int& exit_code) const;

    // Declared in dependency order: each member uses only those above it, so destruction is the reverse.
    DaemonConfig cfg_;
    std::unique_ptr<ModelSlot> slot_;
    hal::SystemClock system_clock_;
    std::unique_ptr<hal::VirtualClock> virtual_clock_;  // --virtual-time
    hal::Clock* clock_ = nullptr;                       // one of the two above
    std::unique_ptr<hal::Camera> camera_;
    std::unique_ptr<hal::Gpio> gpio_;
    hal::CameraConfig cam_;
    Transports transports_;
    std::unique_ptr<Controller> controller_;
    std::unique_ptr<LandmarkErrorMeasure> error_;  // host-sim with ground truth only
    std::unique_ptr<Pipeline> pipeline_;
    std::unique_ptr<ModelCatalog> models_;
    std::unique_ptr<ModbusControl> modbus_handler_;
    std::unique_ptr<downstream::ControlServer> control_server_;  // control.modbus.enabled
    std::unique_ptr<control::ControlSocket> socket_;                 // gpio.sim.socket; stopped first
};

// Runs facecapd; returns the process exit code (0 ok, 1 configuration or start-up error, 2 a host-sim run
// that ended in the error state). Expects SIGINT/SIGTERM to be blocked in every thread (main does that).
int run_daemon(const DaemonArgs& args);

}  // namespace facecap::daemon
