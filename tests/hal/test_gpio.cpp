// GPIO: debouncing, LED patterns, the sim timeline (frame n, time t, end of stream, presses from the
// application), and the gpiod backend's errors when no chip is present.
#include <gtest/gtest.h>

#include "facecap/hal/gpio.hpp"
#include "facecap/hal/internal/gpiod_compat.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/hal/sim_timeline.hpp"
#include "hal_test_util.hpp"

using namespace facecap::hal;
constexpr Nanos ms = 1'000'000;

TEST(Debouncer, BouncingPressGivesOnePress) {
    Debouncer d(30 * ms);
    int presses = 0, releases = 0;
    Nanos press_time = -1;
    auto drain = [&](Nanos now) {
        while (auto e = d.poll(now)) {
            if (e->first == ButtonEvent::Kind::press) {
                ++presses;
                press_time = e->second;
            } else {
                ++releases;
            }
        }
    };
    // Contact bounce: 9 edges within 8 ms, each poll inside the window sees nothing settled.
    Nanos t = 100 * ms;
    bool level = false;
    for (int i = 0; i < 9; ++i) {
        level = !level;
        d.edge(level, t);
        drain(t);
        t += ms;
    }
    EXPECT_TRUE(level);
    EXPECT_EQ(presses, 0);
    ASSERT_TRUE(d.deadline());
    EXPECT_EQ(*d.deadline(), 108 * ms + 30 * ms);
    drain(137 * ms);
    EXPECT_EQ(presses, 0);
    drain(138 * ms);
    EXPECT_EQ(presses, 1);
    EXPECT_EQ(press_time, 108 * ms);
    EXPECT_FALSE(d.deadline());
    // A glitch shorter than the window while held changes nothing.
    d.edge(false, 300 * ms);
    d.edge(true, 302 * ms);
    drain(400 * ms);
    EXPECT_EQ(presses, 1);
    EXPECT_EQ(releases, 0);
    // Bouncing release.
    for (int i = 0; i < 5; ++i) d.edge(i % 2 == 0 ? false : true, (500 + i) * ms);
    drain(600 * ms);
    EXPECT_EQ(releases, 1);
    EXPECT_FALSE(d.pressed());
}

TEST(Debouncer, ZeroWindowIsImmediate) {
    Debouncer d(0);
    d.edge(true, 5);
    auto e = d.poll(5);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->first, ButtonEvent::Kind::press);
}

TEST(Led, Patterns) {
    EXPECT_FALSE(led_level(LedState::off, 0));
    EXPECT_TRUE(led_level(LedState::tracking, 123 * ms));
    EXPECT_TRUE(led_level(LedState::idle, 50 * ms));
    EXPECT_FALSE(led_level(LedState::idle, 500 * ms));
    EXPECT_TRUE(led_level(LedState::idle, 2050 * ms));
    EXPECT_TRUE(led_level(LedState::error, 100 * ms));
    EXPECT_FALSE(led_level(LedState::error, 200 * ms));
    EXPECT_EQ(led_state_name(LedState::tracking), "tracking");
}

TEST(GpioScript, Parse) {
    auto s = parse_gpio_script("start@frame:0, stop@end");
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0].when, ScriptedPress::When::frame);
    EXPECT_EQ(s[0].frame, 0u);
    EXPECT_EQ(s[0].label, "start");
    EXPECT_EQ(s[1].when, ScriptedPress::When::end);
    s = parse_gpio_script(" t:1.5s ,x@t:250ms,frame:42, t:2");
    ASSERT_EQ(s.size(), 4u);
    EXPECT_EQ(s[0].time_ns, 1'500'000'000);
    EXPECT_EQ(s[0].label, "press");
    EXPECT_EQ(s[1].time_ns, 250 * ms);
    EXPECT_EQ(s[2].frame, 42u);
    EXPECT_EQ(s[3].time_ns, 2'000'000'000);
    EXPECT_TRUE(parse_gpio_script("").empty());
    for (const char* bad :
         {"start@frame:x", "frame:-1", "t:abc", "@end", "soon", "a,,b", "t:-2s", "b@d@end"}) {
        try {
            parse_gpio_script(bad);
            ADD_FAILURE() << "accepted " << bad;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("gpio script"), std::string::npos) << e.what();
        }
    }
}

TEST(GpioScript, HoldTimes) {
    auto s = parse_gpio_script("train@frame:10+2.5s, t:1s+300ms, end+1, frame:3");
    ASSERT_EQ(s.size(), 4u);
    EXPECT_EQ(s[0].label, "train");
    EXPECT_EQ(s[0].frame, 10u);
    EXPECT_EQ(s[0].hold_ns, 2'500'000'000);
    EXPECT_EQ(s[1].time_ns, 1'000'000'000);
    EXPECT_EQ(s[1].hold_ns, 300 * ms);
    EXPECT_EQ(s[2].when, ScriptedPress::When::end);
    EXPECT_EQ(s[2].hold_ns, 1'000'000'000);
    EXPECT_EQ(s[3].hold_ns, 0);
    for (const char* bad : {"frame:1+", "frame:1+x", "frame:1+-2s", "t:1+2+3"}) {
        try {
            parse_gpio_script(bad);
            ADD_FAILURE() << "accepted " << bad;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("+HOLD"), std::string::npos) << e.what();
        }
    }
}

TEST(SimGpio, HeldScriptedPressIsReleasedAfterItsHoldTime) {
    VirtualClock clock(1000 * ms, 0, true);
    GpioOptions o;
    o.clock = &clock;
    o.sim_script = "train@frame:2+1500ms";
    o.sim_timeline = std::make_shared<SimTimeline>();
    auto gpio = create_gpio("sim", o);
    o.sim_timeline->frame(2);
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::press);
    EXPECT_EQ(e->time_ns, 1000 * ms);
    clock.advance(1499 * ms);
    EXPECT_FALSE(gpio->poll_event());
    clock.advance(ms);
    e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::release);
    EXPECT_EQ(e->time_ns, 2500 * ms);
    EXPECT_EQ(e->origin, "script:train");
    EXPECT_EQ(gpio->press_count(), 1u);
}

TEST(SimGpio, HoldAndPressFromTheApplication) {
    VirtualClock clock(0, 0, true);
    GpioOptions o;
    o.clock = &clock;
    auto gpio = make_sim_gpio(o);
    gpio->hold(2500 * ms, "socket");
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::press);
    EXPECT_EQ(e->origin, "socket");
    EXPECT_FALSE(gpio->poll_event());
    // wait_event sleeps on the (auto-advancing) clock to the release.
    e = gpio->wait_event(10'000 * ms);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::release);
    EXPECT_EQ(e->time_ns, 2500 * ms);
    gpio->press("socket");
    EXPECT_EQ(gpio->poll_event()->kind, ButtonEvent::Kind::press);
    e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::release);
    EXPECT_EQ(e->time_ns, 2500 * ms);
    EXPECT_EQ(e->presses, 2u);
    EXPECT_EQ(gpio->press_count(), 2u);
}

TEST(SimGpio, StartAtFirstFrameStopAfterLast) {
    VirtualClock clock;
    GpioOptions o;
    o.clock = &clock;
    o.sim_script = "start@frame:0, stop@end";
    const auto timeline = o.sim_timeline = std::make_shared<SimTimeline>();
    auto gpio = create_gpio("sim", o);
    EXPECT_FALSE(gpio->poll_event());
    clock.advance(40 * ms);
    timeline->frame(0);
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "script:start");
    EXPECT_EQ(e->time_ns, 40 * ms);
    EXPECT_EQ(e->presses, 1u);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::press);
    // A scripted press without +HOLD is released at once (same time).
    e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::release);
    EXPECT_EQ(e->time_ns, 40 * ms);
    for (std::uint64_t n = 1; n < 10; ++n) timeline->frame(n);
    EXPECT_FALSE(gpio->poll_event());
    timeline->end_of_stream();
    e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "script:stop");
    EXPECT_EQ(gpio->press_count(), 2u);
    ASSERT_TRUE(gpio->poll_event());  // its release
    timeline->end_of_stream();
    EXPECT_FALSE(gpio->poll_event());
}

TEST(SimGpio, PressesAtTimesInVirtualTime) {
    VirtualClock clock(1000 * ms, 0, true);
    GpioOptions o;
    o.clock = &clock;
    o.sim_script = "a@t:2s, b@t:500ms, c@frame:5";
    o.sim_timeline = std::make_shared<SimTimeline>();
    auto gpio = create_gpio("sim", o);
    clock.advance(499 * ms);
    EXPECT_FALSE(gpio->poll_event());
    clock.advance(ms);
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "script:b");
    EXPECT_EQ(e->time_ns, 1500 * ms);
    ASSERT_EQ(gpio->poll_event()->kind, ButtonEvent::Kind::release);
    // Waiting sleeps on the Clock to the next scripted time (auto-advancing virtual clock: instantly).
    e = gpio->wait_event(10'000 * ms);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "script:a");
    EXPECT_EQ(clock.monotonic_ns(), 3000 * ms);
    ASSERT_EQ(gpio->poll_event()->kind, ButtonEvent::Kind::release);
    o.sim_timeline->frame(7);  // frame 5 was dropped: the press still happens
    e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "script:c");
}

TEST(SimGpio, FrameAndEndItemsNeedTheCamerasTimeline) {
    VirtualClock clock;
    GpioOptions o;
    o.clock = &clock;
    for (const char* script : {"start@frame:0", "stop@end"}) {
        o.sim_script = script;
        try {
            (void)create_gpio("sim", o);
            ADD_FAILURE() << script << " accepted without a timeline";
        } catch (const GpioError& e) {
            EXPECT_NE(std::string(e.what()).find("timeline"), std::string::npos) << e.what();
        }
    }
    o.sim_script = "a@t:1s";
    EXPECT_NO_THROW((void)create_gpio("sim", o));
}

TEST(SimTimeline, AnnouncingCameraWritesDeliveredFramesAndTheEnd) {
    // Six flat frames, then the end of the stream.
    struct SixFrames final : FrameGenerator {
        void configure(cv::Size) override {}
        bool generate(std::uint64_t index, cv::Mat& luma) override {
            luma.setTo(static_cast<int>(index * 10));
            return index < 6;
        }
    };
    VirtualClock clock(0, 0, true);
    CameraOptions co;
    co.clock = &clock;
    co.pacing = SimPacing::asfast;
    co.generator = std::make_shared<SixFrames>();
    const auto timeline = std::make_shared<SimTimeline>();
    auto camera = announce_frames(create_camera("sim", co), timeline);
    EXPECT_EQ(camera->backend(), "sim");
    CameraConfig c;
    c.width = 16;
    c.height = 8;
    c.fps = 30;
    EXPECT_EQ(camera->configure(c).width, 16);
    EXPECT_EQ(camera->config().width, 16);
    camera->start();
    EXPECT_FALSE(timeline->last_frame());
    Frame f;
    std::uint64_t delivered = 0;
    CaptureStatus st;
    while ((st = camera->next(f, -1)) == CaptureStatus::ok) {
        EXPECT_EQ(timeline->last_frame(), f.sequence);
        EXPECT_FALSE(timeline->ended());
        ++delivered;
    }
    EXPECT_EQ(st, CaptureStatus::end_of_stream);
    EXPECT_TRUE(timeline->ended());
    EXPECT_EQ(delivered, 6u);
    EXPECT_EQ(camera->stats().delivered, 6u);
    EXPECT_EQ(timeline->last_frame(), 5u);
}

TEST(SimGpio, BouncingInjectedEdgesGiveOnePress) {
    VirtualClock clock;
    GpioOptions o;
    o.clock = &clock;
    o.debounce_ns = 20 * ms;
    auto gpio = make_sim_gpio(o);
    for (int i = 0; i < 12; ++i) {
        gpio->inject_edge(i % 2 == 0);
        EXPECT_FALSE(gpio->poll_event());
        clock.advance(ms / 2);
    }
    gpio->inject_edge(true);
    clock.advance(19 * ms);
    EXPECT_FALSE(gpio->poll_event());
    clock.advance(ms);
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, ButtonEvent::Kind::press);
    EXPECT_EQ(e->origin, "edge");
    EXPECT_FALSE(gpio->poll_event());
    EXPECT_EQ(gpio->press_count(), 1u);
}

TEST(GpiodGpio, NoChipGivesAClearError) {
    GpioOptions o;
    o.chip = "gpiochip-none-such";
    o.button_line = 17;
    try {
        auto g = create_gpio("gpiod", o);
        FAIL() << "opened a chip that does not exist";
    } catch (const GpioError& e) {
        EXPECT_NE(std::string(e.what()).find("gpio chip gpiochip-none-such"), std::string::npos) << e.what();
    }
    try {
        create_gpio("relay", o);
        FAIL();
    } catch (const GpioError& e) {
        EXPECT_STREQ(e.what(), "unknown gpio backend 'relay' (known: gpiod, sim)");
    }
}

TEST(GpiodGpio, RealChipIfPresent) {
    if (!std::filesystem::exists("/dev/gpiochip0")) GTEST_SKIP() << "no /dev/gpiochip0";
    GpioOptions o;
    o.chip = "gpiochip0";
    o.button_line = 100000;
    try {
        create_gpio("gpiod", o);
        FAIL();
    } catch (const GpioError& e) {
        EXPECT_NE(std::string(e.what()).find("button line 100000 does not exist"), std::string::npos)
            << e.what();
    }
}

// The gpiod seam's chip lookup (used by the libgpiod 2 backend, which opens chips by path): no chip needed.
TEST(GpiodChip, BoardChipNamesResolveToDevicePaths) {
    using facecap::hal::internal::gpiod_seam::resolve_chip;
    const std::vector<facecap::hal::internal::gpiod_seam::ChipEntry> pi5 = {
        {"/dev/gpiochip0", "gpio-brcmstb@107d508500"}, {"/dev/gpiochip4", "pinctrl-rp1"}};
    EXPECT_EQ(resolve_chip("/dev/gpiochip4", pi5), "/dev/gpiochip4");
    EXPECT_EQ(resolve_chip("4", pi5), "/dev/gpiochip4");
    EXPECT_EQ(resolve_chip("gpiochip0", pi5), "/dev/gpiochip0");
    EXPECT_EQ(resolve_chip("pinctrl-rp1", pi5), "/dev/gpiochip4");
    try {
        resolve_chip("pinctrl-bcm2711", pi5);
        FAIL();
    } catch (const GpioError& e) {
        EXPECT_STREQ(e.what(),
                     "gpio chip pinctrl-bcm2711: no chip with that name or label (present: /dev/gpiochip0 "
                     "'gpio-brcmstb@107d508500', /dev/gpiochip4 'pinctrl-rp1')");
    }
    try {
        resolve_chip("pinctrl-rp1", {});
        FAIL();
    } catch (const GpioError& e) {
        EXPECT_STREQ(e.what(), "gpio chip pinctrl-rp1: no chip with that name or label (no /dev/gpiochip* present)");
    }
}

TEST(GpiodChip, LinesOutsideTheChipAreNamed) {
    using facecap::hal::internal::gpiod_seam::check_line;
    EXPECT_NO_THROW(check_line("gpiochip4", 54, 0, "button"));
    EXPECT_NO_THROW(check_line("gpiochip4", 54, 53, "LED"));
    try {
        check_line("gpiochip4", 54, 54, "LED");
        FAIL();
    } catch (const GpioError& e) {
        EXPECT_STREQ(e.what(), "gpio chip gpiochip4: LED line 54 does not exist (the chip has lines 0..53)");
    }
    EXPECT_THROW(check_line("gpiochip4", 54, -1, "button"), GpioError);
    EXPECT_THROW(check_line("gpiochip4", 0, 0, "button"), GpioError);
}

// The chip paths themselves need a chip: there is no gpio-sim kernel module in CI, so this says so.
TEST(GpiodChip, ChipPathIfPresent) {
    if (!std::filesystem::exists("/dev/gpiochip0"))
        GTEST_SKIP() << "no /dev/gpiochip0 (no GPIO chip or gpio-sim module here): the libgpiod "
                     << FACECAP_GPIOD_API << " chip path is not exercised";
    GpioOptions o;
    o.chip = "/dev/gpiochip0";
    o.button_line = 100000;
    EXPECT_THROW(create_gpio("gpiod", o), GpioError);
}
