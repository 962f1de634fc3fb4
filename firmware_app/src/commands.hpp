// The daemon's commands, in one place: the control socket's line commands and the Modbus control server's
// handler, both calling the same Controller, ModelCatalog and Pipeline.
#pragma once

#include <string>
#include <string_view>

#include "controller.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/control/control_socket.hpp"
#include "facecap/hal/gpio.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "model_store.hpp"
#include "pipeline.hpp"

namespace facecap::daemon {

// What the commands act on. Everything must outlive the socket and the control server that use it.
struct CommandTargets {
    Controller& controller;
    ModelCatalog& models;
    Pipeline& pipeline;
    hal::Gpio& gpio;
    hal::SimGpio* sim_button = nullptr;  // the sim board's button: `press` and `hold` (null: not offered)
};

// Modbus COMMAND and model-selection registers (docs/protocol.md).
class ModbusControl final : public downstream::ControlHandler {
  public:
    explicit ModbusControl(const CommandTargets& t) : t_(t) {}
    bool on_start() override;
    bool on_stop() override;
    bool on_start_training() override;
    bool on_metadata(const std::string& scene, const std::string& take, const std::string& actor) override;
    // Loads and validates the model on this (the server's) thread; it is used from the next tracking take.
    bool on_select_model(int index) override;

  private:
    CommandTargets t_;
};

// Adds the daemon's commands to the control socket (docs/daemon.md "Control socket"); returns the list of
// commands for the log.
std::string register_socket_commands(control::ControlSocket& socket, const CommandTargets& t);

// `hold` argument: SECONDS in 0..3600 -> nanoseconds; throws std::invalid_argument with the reply text.
hal::Nanos parse_hold_seconds(std::string_view args);

}  // namespace facecap::daemon
