// The sim GPIO, exposed for tests and tools that want to feed raw (bouncing) edges.
#pragma once

#include "facecap/hal/gpio.hpp"

namespace facecap::hal {

class SimGpio : public Gpio {
  public:
    // A raw button edge at the Clock's current time, debounced like a real line.
    virtual void inject_edge(bool pressed) = 0;
};

// Creates the sim GPIO directly (the registry's "sim" backend returns the same type).
std::unique_ptr<SimGpio> make_sim_gpio(const GpioOptions& options);

}  // namespace facecap::hal
