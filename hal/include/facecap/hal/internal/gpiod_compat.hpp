// The one seam over libgpiod: the button and LED lines of one chip. gpiod_v1.cpp implements it on the
// libgpiod 1.6 C++ binding (bookworm); a libgpiod 2 implementation replaces that file only.
#pragma once

#include <memory>
#include <vector>

#include "facecap/hal/gpio.hpp"

namespace facecap::hal::internal::gpiod_seam {

struct Edge {
    bool rising = false;  // physical level went high
    Nanos time_ns = 0;    // kernel timestamp (CLOCK_MONOTONIC on Linux >= 5.7)
};

class Lines {
  public:
    // Opens the chip, requests the button line for both edges (with bias) and the LED line as an output
    // (dark). Throws GpioError naming the chip, the line and the reason.
    explicit Lines(const GpioOptions& options);
    ~Lines();
    Lines(const Lines&) = delete;
    Lines& operator=(const Lines&) = delete;

    int event_fd() const;            // readable when button edges are waiting
    std::vector<Edge> read_edges();  // the waiting edges
    bool button_high() const;        // current physical level
    bool has_led() const;
    void set_led_high(bool high);  // physical level

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace facecap::hal::internal::gpiod_seam
