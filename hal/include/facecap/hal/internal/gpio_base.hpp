// Shared event queue, press counter and LED state of the GPIO backends.
#pragma once

#include <condition_variable>
#include <deque>
#include <mutex>

#include "facecap/hal/gpio.hpp"

namespace facecap::hal::internal {

class GpioBase {
  public:
    // Queues a debounced event; presses are counted.
    void push(ButtonEvent::Kind kind, Nanos time_ns, std::string origin) {
        std::lock_guard lock(mu_);
        if (kind == ButtonEvent::Kind::press) ++presses_;
        queue_.push_back({kind, time_ns, presses_, std::move(origin)});
        cv_.notify_all();
    }
    std::optional<ButtonEvent> pop() {
        std::lock_guard lock(mu_);
        return pop_locked();
    }
    // Waits up to timeout_ns (real time) for an event.
    std::optional<ButtonEvent> wait(Nanos timeout_ns) {
        std::unique_lock lock(mu_);
        cv_.wait_for(lock, std::chrono::nanoseconds(std::max<Nanos>(0, timeout_ns)),
                     [&] { return !queue_.empty(); });
        return pop_locked();
    }
    std::uint64_t presses() const {
        std::lock_guard lock(mu_);
        return presses_;
    }
    void wake() { cv_.notify_all(); }

  protected:
    std::optional<ButtonEvent> pop_locked() {
        if (queue_.empty()) return std::nullopt;
        ButtonEvent e = std::move(queue_.front());
        queue_.pop_front();
        return e;
    }
    mutable std::mutex mu_;
    std::condition_variable cv_;
    std::deque<ButtonEvent> queue_;
    std::uint64_t presses_ = 0;
};

}  // namespace facecap::hal::internal
