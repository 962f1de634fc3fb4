// Clocks: the virtual clock moves only when driven; the system clock is monotonic.
#include <thread>

#include <gtest/gtest.h>

#include "facecap/hal/clock.hpp"

using namespace facecap::hal;

TEST(VirtualClock, AutoAdvanceJumpsToDeadline) {
    VirtualClock c(1000, 5000, true);
    EXPECT_EQ(c.monotonic_ns(), 1000);
    EXPECT_EQ(c.realtime_ns(), 6000);
    c.sleep_until(41'000'000);
    EXPECT_EQ(c.monotonic_ns(), 41'000'000);
    c.sleep_until(10);  // the past: no change
    EXPECT_EQ(c.monotonic_ns(), 41'000'000);
}

TEST(VirtualClock, ManualBlocksUntilAdvanced) {
    VirtualClock c(0, 0, false);
    bool woke = false;
    std::thread t([&] {
        c.sleep_until(100);
        woke = true;
    });
    c.advance(50);
    c.advance(50);
    t.join();
    EXPECT_TRUE(woke);
    EXPECT_EQ(c.monotonic_ns(), 100);
}

TEST(SystemClock, Monotonic) {
    SystemClock c;
    Nanos a = c.monotonic_ns();
    c.sleep_until(a + 1'000'000);
    EXPECT_GE(c.monotonic_ns(), a + 1'000'000);
    EXPECT_GT(c.realtime_ns(), 1'600'000'000LL * 1'000'000'000LL);
}
