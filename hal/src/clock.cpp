// System and virtual clocks.
#include "facecap/hal/clock.hpp"

#include <cerrno>
#include <ctime>

namespace facecap::hal {
namespace {
Nanos read(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<Nanos>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}
}  // namespace

Nanos SystemClock::monotonic_ns() const {
    return read(CLOCK_MONOTONIC);
}
Nanos SystemClock::realtime_ns() const {
    return read(CLOCK_REALTIME);
}

void SystemClock::sleep_until(Nanos deadline) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline / 1'000'000'000LL);
    ts.tv_nsec = static_cast<long>(deadline % 1'000'000'000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
}

VirtualClock::VirtualClock(Nanos start_ns, Nanos realtime_offset_ns, bool auto_advance)
    : now_(start_ns), realtime_offset_(realtime_offset_ns), auto_advance_(auto_advance) {}

Nanos VirtualClock::monotonic_ns() const {
    std::lock_guard lock(mu_);
    return now_;
}

Nanos VirtualClock::realtime_ns() const {
    std::lock_guard lock(mu_);
    return now_ + realtime_offset_;
}

void VirtualClock::sleep_until(Nanos deadline) {
    std::unique_lock lock(mu_);
    if (auto_advance_) {
        if (deadline > now_) now_ = deadline;
        cv_.notify_all();
        return;
    }
    cv_.wait(lock, [&] { return now_ >= deadline; });
}

void VirtualClock::advance(Nanos delta_ns) {
    std::lock_guard lock(mu_);
    now_ += delta_ns;
    cv_.notify_all();
}

void VirtualClock::set(Nanos now_ns) {
    std::lock_guard lock(mu_);
    if (now_ns > now_) now_ = now_ns;
    cv_.notify_all();
}

}  // namespace facecap::hal
