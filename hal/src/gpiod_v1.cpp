// The libgpiod seam on libgpiod 1.6's C++ binding (v1 API).
#include <gpiod.hpp>

#include <cerrno>
#include <cstring>
#include <system_error>

#include "facecap/hal/internal/gpiod_compat.hpp"

namespace facecap::hal::internal::gpiod_seam {

struct Lines::Impl {
    gpiod::chip chip;
    gpiod::line button;
    gpiod::line led;
    bool led_present = false;
};

namespace {
std::string what_of(const std::exception& e) {
    if (const auto* se = dynamic_cast<const std::system_error*>(&e)) return se->code().message();
    return e.what();
}
}  // namespace

Lines::Lines(const GpioOptions& o) : impl_(std::make_unique<Impl>()) {
    const std::string chip_name = o.chip.empty() ? "gpiochip0" : o.chip;
    try {
        impl_->chip.open(chip_name, gpiod::chip::OPEN_LOOKUP);
    } catch (const std::exception& e) {
        throw GpioError("gpio chip " + chip_name + ": cannot open: " + what_of(e));
    }
    if (!impl_->chip) throw GpioError("gpio chip " + chip_name + ": not found");
    const unsigned lines = impl_->chip.num_lines();
    auto check_line = [&](int line, const char* what) {
        if (line < 0 || static_cast<unsigned>(line) >= lines)
            throw GpioError("gpio chip " + chip_name + ": " + what + " line " + std::to_string(line) +
                            " does not exist (the chip has lines 0.." + std::to_string(lines - 1) + ")");
    };
    check_line(o.button_line, "button");
    if (o.led_line >= 0) check_line(o.led_line, "LED");
    std::bitset<32> flags;
    switch (o.button_bias) {
        case ButtonBias::pull_up:
            flags = gpiod::line_request::FLAG_BIAS_PULL_UP;
            break;
        case ButtonBias::pull_down:
            flags = gpiod::line_request::FLAG_BIAS_PULL_DOWN;
            break;
        case ButtonBias::disabled:
            flags = gpiod::line_request::FLAG_BIAS_DISABLE;
            break;
        case ButtonBias::as_is:
            break;
    }
    try {
        impl_->button = impl_->chip.get_line(static_cast<unsigned>(o.button_line));
        impl_->button.request({o.consumer, gpiod::line_request::EVENT_BOTH_EDGES, flags});
    } catch (const std::exception& e) {
        throw GpioError("gpio chip " + chip_name + ": cannot request button line " +
                        std::to_string(o.button_line) + ": " + what_of(e) + " (in use by another program?)");
    }
    if (o.led_line >= 0) {
        try {
            impl_->led = impl_->chip.get_line(static_cast<unsigned>(o.led_line));
            impl_->led.request({o.consumer, gpiod::line_request::DIRECTION_OUTPUT, {}},
                               o.led_active_low ? 1 : 0);
            impl_->led_present = true;
        } catch (const std::exception& e) {
            throw GpioError("gpio chip " + chip_name + ": cannot request LED line " +
                            std::to_string(o.led_line) + ": " + what_of(e));
        }
    }
}

Lines::~Lines() {
    try {
        if (impl_->led_present) impl_->led.release();
        if (impl_->button) impl_->button.release();
    } catch (...) {
        // Lines are released with the chip anyway.
    }
}

int Lines::event_fd() const {
    return impl_->button.event_get_fd();
}

std::vector<Edge> Lines::read_edges() {
    std::vector<Edge> out;
    for (const auto& e : impl_->button.event_read_multiple())
        out.push_back(
            {e.event_type == gpiod::line_event::RISING_EDGE, static_cast<Nanos>(e.timestamp.count())});
    return out;
}

bool Lines::button_high() const {
    return impl_->button.get_value() != 0;
}
bool Lines::has_led() const {
    return impl_->led_present;
}
void Lines::set_led_high(bool high) {
    if (impl_->led_present) impl_->led.set_value(high ? 1 : 0);
}

}  // namespace facecap::hal::internal::gpiod_seam
