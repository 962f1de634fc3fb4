// The sim GPIO, exposed for the application's control socket and for tests that feed raw (bouncing) edges.
#pragma once

#include <string>

#include "facecap/hal/gpio.hpp"

namespace facecap::hal {

class SimGpio : public Gpio {
  public:
    // A raw button edge at the Clock's current time, debounced like a real line.
    virtual void inject_edge(bool pressed) = 0;
    // A press and its release now, on the Clock (reported with `origin`, e.g. "socket").
    virtual void press(const std::string& origin) = 0;
    // A press now, released `hold_ns` later on the Clock (a long press).
    virtual void hold(Nanos hold_ns, const std::string& origin) = 0;
};

// Creates the sim GPIO directly (the registry's "sim" backend returns the same type).
std::unique_ptr<SimGpio> make_sim_gpio(const GpioOptions& options);

}  // namespace facecap::hal
