// The gpiod GPIO: a thread waits for button edges, debounces them and drives the LED pattern.
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <thread>

#include "facecap/hal/internal/backends.hpp"
#include "facecap/hal/internal/gpio_base.hpp"
#include "facecap/hal/internal/gpiod_compat.hpp"

namespace facecap::hal::internal {
namespace {

class GpiodGpio final : public Gpio {
  public:
    explicit GpiodGpio(const GpioOptions& o)
        : options_(o), lines_(o), debouncer_(o.debounce_ns, pressed_from(lines_.button_high())) {
        wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
        if (wake_fd_ < 0) throw GpioError(std::string("gpiod: eventfd: ") + std::strerror(errno));
        led_since_ = clock_.monotonic_ns();
        thread_ = std::thread([this] { run(); });
    }

    ~GpiodGpio() override {
        stop_ = true;
        poke();
        thread_.join();
        ::close(wake_fd_);
        try {
            lines_.set_led_high(options_.led_active_low);  // dark
        } catch (...) {
        }
    }

    std::string_view backend() const override { return "gpiod"; }
    std::optional<ButtonEvent> poll_event() override { return events_.pop(); }
    std::optional<ButtonEvent> wait_event(Nanos timeout_ns) override { return events_.wait(timeout_ns); }
    void set_led(LedState s) override {
        std::lock_guard lock(mu_);
        if (s != led_) led_since_ = clock_.monotonic_ns();
        led_ = s;
        poke();
    }
    LedState led() const override {
        std::lock_guard lock(mu_);
        return led_;
    }
    std::uint64_t press_count() const override { return events_.presses(); }

  private:
    bool pressed_from(bool high) const { return options_.button_active_low ? !high : high; }
    void poke() {
        const std::uint64_t one = 1;
        [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    }

    void run() {
        bool led_on = false;
        lines_.set_led_high(options_.led_active_low);
        for (;;) {
            const Nanos now = clock_.monotonic_ns();
            LedState led;
            Nanos since;
            {
                std::lock_guard lock(mu_);
                led = led_;
                since = led_since_;
            }
            int timeout_ms = -1;
            if (led == LedState::idle || led == LedState::error) timeout_ms = 20;
            if (const auto d = debouncer_.deadline())
                timeout_ms = static_cast<int>(std::max<Nanos>(0, (*d - now + 999'999) / 1'000'000));
            pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {lines_.event_fd(), POLLIN, 0}};
            if (::poll(fds, 2, timeout_ms) < 0 && errno != EINTR) break;
            if (fds[0].revents & POLLIN) {
                std::uint64_t v = 0;
                [[maybe_unused]] const ssize_t n = ::read(wake_fd_, &v, sizeof v);
                if (stop_) break;
            }
            const Nanos after = clock_.monotonic_ns();
            if (fds[1].revents & POLLIN) {
                for (const auto& e : lines_.read_edges()) {
                    // Pre-5.7 kernels stamp edges with CLOCK_REALTIME: fall back to the read time.
                    const Nanos t =
                        (e.time_ns > after + 1'000'000'000LL || e.time_ns <= 0) ? after : e.time_ns;
                    debouncer_.edge(pressed_from(e.rising), t);
                }
            }
            if (auto e = debouncer_.poll(after)) events_.push(e->first, e->second, "gpio");
            const bool want = led_level(led, after - since);
            if (want != led_on) {
                lines_.set_led_high(options_.led_active_low ? !want : want);
                led_on = want;
            }
        }
    }

    GpioOptions options_;
    gpiod_seam::Lines lines_;
    Debouncer debouncer_;
    SystemClock clock_;
    mutable std::mutex mu_;
    LedState led_ = LedState::off;
    Nanos led_since_ = 0;
    GpioBase events_;
    int wake_fd_ = -1;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

}  // namespace

std::unique_ptr<Gpio> make_gpiod_gpio(const GpioOptions& options) {
    return std::make_unique<GpiodGpio>(options);
}

}  // namespace facecap::hal::internal
