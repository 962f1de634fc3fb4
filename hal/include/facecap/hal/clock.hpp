// Clock: monotonic and realtime time for the HAL, with a virtual clock that tests drive.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

namespace facecap::hal {

using Nanos = std::int64_t;

class Clock {
  public:
    virtual ~Clock() = default;
    virtual Nanos monotonic_ns() const = 0;
    virtual Nanos realtime_ns() const = 0;
    // Blocks until monotonic_ns() >= deadline (virtual clocks block until time is advanced past it).
    virtual void sleep_until(Nanos deadline) = 0;
};

// The system's CLOCK_MONOTONIC and CLOCK_REALTIME.
class SystemClock final : public Clock {
  public:
    Nanos monotonic_ns() const override;
    Nanos realtime_ns() const override;
    void sleep_until(Nanos deadline) override;
};

// Time that moves only when told to. With auto_advance, sleep_until jumps time forward to the deadline,
// so a paced source runs as fast as it is consumed while timestamps still follow the configured rate.
class VirtualClock final : public Clock {
  public:
    explicit VirtualClock(Nanos start_ns = 0, Nanos realtime_offset_ns = 1'700'000'000'000'000'000LL,
                          bool auto_advance = true);
    Nanos monotonic_ns() const override;
    Nanos realtime_ns() const override;
    void sleep_until(Nanos deadline) override;
    void advance(Nanos delta_ns);
    void set(Nanos now_ns);

  private:
    mutable std::mutex mu_;
    std::condition_variable cv_;
    Nanos now_;
    Nanos realtime_offset_;
    bool auto_advance_;
};

}  // namespace facecap::hal
