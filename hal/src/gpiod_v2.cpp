// The libgpiod seam on libgpiod 2's C++ binding (v2 API: chip paths, line requests, edge event buffers).
// Chosen at build time by hal/CMakeLists.txt when libgpiodcxx >= 2 is found (trixie, Raspberry Pi OS 13).
#include <gpiod.hpp>

#include <chrono>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "facecap/hal/internal/gpiod_compat.hpp"

namespace facecap::hal::internal::gpiod_seam {

struct Lines::Impl {
    std::optional<gpiod::chip> chip;
    std::optional<gpiod::line_request> button;
    std::optional<gpiod::line_request> led;
    gpiod::line::offset button_offset = 0;
    gpiod::line::offset led_offset = 0;
    gpiod::edge_event_buffer events{16};
};

namespace {
std::string what_of(const std::exception& e) {
    if (const auto* se = dynamic_cast<const std::system_error*>(&e)) return se->code().message();
    return e.what();
}

// The chips under /dev with their labels, for resolve_chip(); a chip that cannot be opened is left out.
std::vector<ChipEntry> dev_chips() {
    std::vector<ChipEntry> out;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
        const std::string path = entry.path().string();
        if (entry.path().filename().string().rfind("gpiochip", 0) != 0) continue;
        try {
            if (!gpiod::is_gpiochip_device(path)) continue;
            gpiod::chip chip(path);
            out.push_back({path, chip.get_info().label()});
        } catch (const std::exception&) {
        }
    }
    return out;
}

gpiod::line::bias bias_of(ButtonBias b) {
    switch (b) {
        case ButtonBias::pull_up:
            return gpiod::line::bias::PULL_UP;
        case ButtonBias::pull_down:
            return gpiod::line::bias::PULL_DOWN;
        case ButtonBias::disabled:
            return gpiod::line::bias::DISABLED;
        case ButtonBias::as_is:
            break;
    }
    return gpiod::line::bias::AS_IS;
}
}  // namespace

Lines::Lines(const GpioOptions& o) : impl_(std::make_unique<Impl>()) {
    const std::string chip_name = o.chip.empty() ? "gpiochip0" : o.chip;
    const std::string path = resolve_chip(chip_name, dev_chips());
    try {
        impl_->chip.emplace(path);
    } catch (const std::exception& e) {
        throw GpioError("gpio chip " + chip_name + " (" + path + "): cannot open: " + what_of(e));
    }
    const unsigned lines = static_cast<unsigned>(impl_->chip->get_info().num_lines());
    check_line(chip_name, lines, o.button_line, "button");
    if (o.led_line >= 0) check_line(chip_name, lines, o.led_line, "LED");
    impl_->button_offset = static_cast<unsigned>(o.button_line);
    try {
        gpiod::line_settings settings;
        settings.set_direction(gpiod::line::direction::INPUT)
            .set_edge_detection(gpiod::line::edge::BOTH)
            .set_bias(bias_of(o.button_bias))
            .set_event_clock(gpiod::line::clock::MONOTONIC);
        impl_->button.emplace(impl_->chip->prepare_request()
                                  .set_consumer(o.consumer)
                                  .add_line_settings(impl_->button_offset, settings)
                                  .do_request());
    } catch (const std::exception& e) {
        throw GpioError("gpio chip " + chip_name + ": cannot request button line " +
                        std::to_string(o.button_line) + ": " + what_of(e) + " (in use by another program?)");
    }
    if (o.led_line >= 0) {
        impl_->led_offset = static_cast<unsigned>(o.led_line);
        try {
            gpiod::line_settings settings;
            settings.set_direction(gpiod::line::direction::OUTPUT)
                .set_output_value(o.led_active_low ? gpiod::line::value::ACTIVE : gpiod::line::value::INACTIVE);
            impl_->led.emplace(impl_->chip->prepare_request()
                                   .set_consumer(o.consumer)
                                   .add_line_settings(impl_->led_offset, settings)
                                   .do_request());
        } catch (const std::exception& e) {
            throw GpioError("gpio chip " + chip_name + ": cannot request LED line " +
                            std::to_string(o.led_line) + ": " + what_of(e));
        }
    }
}

Lines::~Lines() {
    try {
        if (impl_->led) impl_->led->release();
        if (impl_->button) impl_->button->release();
    } catch (...) {
        // Lines are released with the chip anyway.
    }
}

int Lines::event_fd() const {
    return impl_->button->fd();
}

std::vector<Edge> Lines::read_edges() {
    std::vector<Edge> out;
    if (!impl_->button->wait_edge_events(std::chrono::nanoseconds(0))) return out;
    impl_->button->read_edge_events(impl_->events);
    for (const auto& e : impl_->events)
        out.push_back({e.type() == gpiod::edge_event::event_type::RISING_EDGE,
                       static_cast<Nanos>(e.timestamp_ns())});
    return out;
}

bool Lines::button_high() const {
    return impl_->button->get_value(impl_->button_offset) == gpiod::line::value::ACTIVE;
}
bool Lines::has_led() const {
    return impl_->led.has_value();
}
void Lines::set_led_high(bool high) {
    if (impl_->led)
        impl_->led->set_value(impl_->led_offset, high ? gpiod::line::value::ACTIVE : gpiod::line::value::INACTIVE);
}

}  // namespace facecap::hal::internal::gpiod_seam
