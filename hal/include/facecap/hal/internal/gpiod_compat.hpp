// The one seam over libgpiod: the button and LED lines of one chip. gpiod_v1.cpp implements it on the
// libgpiod 1.6 C++ binding (bookworm), gpiod_v2.cpp on libgpiod 2 (trixie); hal/CMakeLists.txt compiles the
// one that matches the libgpiodcxx found. The chip-name and line checks below need no libgpiod (gpiod_chip.cpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "facecap/hal/gpio.hpp"

namespace facecap::hal::internal::gpiod_seam {

struct Edge {
    bool rising = false;  // physical level went high
    Nanos time_ns = 0;    // kernel timestamp (CLOCK_MONOTONIC on Linux >= 5.7)
};

// A GPIO character device and its label, e.g. {"/dev/gpiochip0", "pinctrl-bcm2711"}.
struct ChipEntry {
    std::string path;
    std::string label;
};

// The device path of a board file's `gpio.chip`: a path (/dev/gpiochip4), a number (4), a device name
// (gpiochip4) or a chip label (pinctrl-rp1), looked up in `present`. Throws GpioError naming the chip and
// what is present when a label matches no chip.
std::string resolve_chip(const std::string& name, const std::vector<ChipEntry>& present);

// Throws GpioError naming the chip, the line's role and the chip's range when `line` is not one of its lines.
void check_line(const std::string& chip, unsigned chip_lines, int line, const char* role);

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
