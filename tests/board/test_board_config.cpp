// Board files: every shipped board parses; broken ones are refused naming file, key and value;
// --set overrides are validated; the factories build working HAL objects from host-sim.yaml.
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include "facecap/board/config.hpp"
#include "facecap/board/factory.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/hal/image_io.hpp"
#include "test_data.hpp"

using namespace facecap;
using board::BoardError;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    fs::path d =
        fs::temp_directory_path() / ("fcb_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

board::VariableLookup lookup_with(std::map<std::string, std::string> vars) {
    return [vars](std::string_view k) -> std::optional<std::string> {
        if (auto it = vars.find(std::string(k)); it != vars.end()) return it->second;
        return std::nullopt;
    };
}

board::VariableLookup data_lookup() {
    return lookup_with({{"FACECAP_DATA", facecap::test::data_dir().string()}});
}

const char* kMinimal = R"(%YAML:1.0
---
camera:
  backend: sim
  width: 720
  height: 576
  fps: 25
  sim:
    path: /frames
gpio:
  backend: sim
model:
  path: /m.fcm
)";

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
}

// Loads `text` and returns the BoardError message ("" when it loads).
std::string refusal(const std::string& text, const std::vector<std::string>& overrides = {}) {
    const fs::path dir = temp_dir();
    const fs::path f = write(dir, "b.yaml", text);
    try {
        board::load_board(f, overrides, data_lookup());
    } catch (const BoardError& e) {
        EXPECT_EQ(e.file(), f.string());
        return e.what();
    }
    return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
}

}  // namespace

TEST(BoardFiles, EveryShippedBoardParses) {
    const fs::path dir = board::board_files_dir();
    for (const char* name : {"rpi4.yaml", "rpi5.yaml", "cm4.yaml", "host-sim.yaml"}) {
        SCOPED_TRACE(name);
        const auto b = board::load_board(dir / name, {}, data_lookup());
        EXPECT_FALSE(b.entries().empty());
        EXPECT_GT(b.integer("camera.width"), 0);
        EXPECT_GT(b.number("camera.fps"), 0);
        EXPECT_FALSE(b.text("model.path").empty());
        EXPECT_TRUE(b.has("downstream.modbus.host"));
        EXPECT_TRUE(b.has("downstream.udp.port"));
        EXPECT_TRUE(b.has("control.modbus.port"));
    }
    const auto pi4 = board::load_board(dir / "rpi4.yaml", {}, data_lookup());
    EXPECT_EQ(pi4.text("camera.backend"), "libcamera");
    EXPECT_EQ(pi4.text("gpio.backend"), "gpiod");
    EXPECT_EQ(pi4.integer("gpio.button.line"), 17);
    EXPECT_EQ(pi4.integer("gpio.led.line"), 27);
    const auto cm4 = board::load_board(dir / "cm4.yaml", {}, data_lookup());
    EXPECT_EQ(cm4.text("camera.backend"), "v4l2");
    EXPECT_EQ(cm4.text("camera.pixel_format"), "y10p");
    EXPECT_EQ(cm4.integer("downstream.rtu.baud"), 115200);
    const auto sim = board::load_board(dir / "host-sim.yaml", {}, lookup_with({{"FACECAP_DATA", "/data"}}));
    EXPECT_EQ(sim.text("camera.sim.path"), "/data/talking_face/images");
    EXPECT_EQ(sim.text("gpio.sim.script"), "start@frame:0, stop@end");
    EXPECT_EQ(sim.text("gpio.sim.socket"), "/tmp/facecap-host-sim.sock");  // XDG_RUNTIME_DIR unset
    EXPECT_EQ(sim.text("downstream.modbus.host"), "127.0.0.1");
    EXPECT_EQ(sim.integer("downstream.modbus.port"), 5020);
    EXPECT_EQ(sim.integer("control.modbus.port"), 1502);
    EXPECT_EQ(sim.strings("control.modbus.allow"), std::vector<std::string>{"127.0.0.0/8"});
    // The Pi boards listen on every interface and admit loopback, the private ranges and link-local (the
    // key's default); an explicit empty list admits every address.
    const std::vector<std::string> private_networks = {"127.0.0.0/8", "10.0.0.0/8", "172.16.0.0/12",
                                                       "192.168.0.0/16", "169.254.0.0/16"};
    for (const char* name : {"rpi4.yaml", "rpi5.yaml", "cm4.yaml"}) {
        const auto pi = board::load_board(dir / name, {}, data_lookup());
        EXPECT_EQ(pi.text("control.modbus.bind"), "0.0.0.0") << name;
        EXPECT_EQ(pi.strings("control.modbus.allow"), private_networks) << name;
        EXPECT_TRUE(board::load_board(dir / name, {"control.modbus.allow="}, data_lookup())
                        .strings("control.modbus.allow")
                        .empty());
    }
    EXPECT_EQ(sim.numbers("calibration.kc").size(), 5u);
    EXPECT_FALSE(sim.boolean("calibration.enabled"));
}

TEST(BoardFiles, DefaultsAndTypes) {
    const auto b = board::load_board(write(temp_dir(), "m.yaml", kMinimal), {}, data_lookup());
    EXPECT_EQ(b.text("camera.pixel_format"), "auto");
    EXPECT_EQ(b.integer("gpio.button.debounce_ms"), 30);
    EXPECT_EQ(b.integer("control.modbus.port"), 1502);
    EXPECT_FALSE(b.boolean("camera.sim.loop"));
    EXPECT_DOUBLE_EQ(b.number("camera.fps"), 25.0);
    EXPECT_DOUBLE_EQ(b.number("camera.width"), 720.0);  // integers read as numbers too
    EXPECT_DOUBLE_EQ(b.number("tracker.au_limit"), 0.0);  // no AU limit unless a board sets one
    EXPECT_FALSE(b.has("gpio.led.line"));
    EXPECT_THROW(b.integer("camera.backend"), BoardError);
    EXPECT_THROW(b.text("camera.nope"), BoardError);
    try {
        b.integer("gpio.led.line");
        FAIL();
    } catch (const BoardError& e) {
        EXPECT_EQ(e.key(), "gpio.led.line");
        EXPECT_NE(std::string(e.what()).find("is not set"), std::string::npos);
    }
}

TEST(BoardFiles, RelativePathsAreRelativeToTheBoardFile) {
    const fs::path dir = temp_dir();
    const auto b = board::load_board(write(dir, "r.yaml", replace(kMinimal, "/m.fcm", "models/x.fcm")), {},
                                     data_lookup());
    EXPECT_EQ(b.text("model.path"), (dir / "models/x.fcm").string());
}

TEST(BoardFiles, BrokenBoardsAreRefused) {
    auto expect = [](const std::string& msg, const std::string& key, const std::string& what) {
        if (!key.empty()) {
            EXPECT_NE(msg.find(": " + key + ": "), std::string::npos) << msg;
        }
        EXPECT_NE(msg.find(what), std::string::npos) << "wanted '" << what << "' in: " << msg;
    };
    EXPECT_EQ(refusal(kMinimal), "");
    expect(refusal(replace(kMinimal, "  fps: 25\n", "")), "camera.fps", "missing (required)");
    expect(refusal(replace(kMinimal, "backend: sim\n  width", "backend: webcam\n  width")), "camera.backend",
           "'webcam' is not allowed; expected one of libcamera, v4l2, sim");
    expect(refusal(replace(kMinimal, "  sim:\n    path: /frames\n", "")), "camera.sim.path",
           "required when camera.backend is sim");
    expect(refusal(replace(kMinimal, "fps: 25", "fps: fast")), "camera.fps",
           "'fast' is not allowed; expected a number in 0.1..1000");
    expect(refusal(replace(kMinimal, "fps: 25", "fsp: 25")), "camera.fsp",
           "unknown key (known keys in camera: backend, device");
    expect(refusal(std::string(kMinimal) + "cammera:\n  x: 1\n"), "cammera",
           "unknown key (known sections: unit, camera");
    expect(refusal(replace(kMinimal, "width: 720", "width: [720, 1]")), "camera.width",
           "a list is not allowed");
    expect(refusal(replace(kMinimal, "width: 720", "width: 72.5")), "camera.width", "'72.5' is not allowed");
    expect(refusal(replace(kMinimal, "width: 720", "width: 9")), "camera.width",
           "a whole number in 16..8192");
    expect(refusal(replace(kMinimal, "path: /frames", "path: \"${NOT_SET_ANYWHERE}/x\"")), "camera.sim.path",
           "NOT_SET_ANYWHERE");
    // Pins.
    const std::string gpiod =
        replace(kMinimal, "gpio:\n  backend: sim\n",
                "gpio:\n  backend: gpiod\n  chip_lines: 58\n  button:\n    line: 17\n  led:\n    line: 27\n");
    EXPECT_EQ(refusal(gpiod), "");
    expect(refusal(replace(gpiod, "line: 17", "line: 99")), "gpio.button.line",
           "99 is not a line of gpiochip0 (lines 0..57)");
    expect(refusal(replace(gpiod, "line: 17", "line: -3")), "gpio.button.line",
           "'-3' is not allowed; expected a whole number in 0..1023");
    expect(refusal(replace(gpiod, "line: 27", "line: 17")), "gpio.led.line", "17 is the button's line too");
    expect(refusal(replace(gpiod, "  button:\n    line: 17\n", "")), "gpio.button.line",
           "required when gpio.backend is gpiod");
    expect(refusal(replace(gpiod, "  button:\n    line: 17\n", "  button: 5\n")), "gpio.button",
           "must be a section");
    // Transports and addresses.
    expect(refusal(std::string(kMinimal) + "downstream:\n  udp:\n    enabled: true\n"), "downstream.udp.host",
           "required when downstream.udp.enabled is true");
    expect(refusal(std::string(kMinimal) + "control:\n  modbus:\n    bind: \"10.0.0.300\"\n"),
           "control.modbus.bind", "not an IPv4 address");
    expect(refusal(std::string(kMinimal) + "control:\n  modbus:\n    allow: [ \"10.0.0.0/33\" ]\n"),
           "control.modbus.allow", "not an IPv4 address or network");
    expect(refusal(std::string(kMinimal) + "calibration:\n  enabled: true\n  fc: [1, 2]\n"), "calibration.cc",
           "required when calibration.enabled");
    expect(refusal(std::string(kMinimal) + "calibration:\n  fc: [1, 2, 3]\n"), "calibration.fc",
           "3 numbers given; expected a list of 2 numbers");
    expect(refusal(std::string(kMinimal) + "camera2: [\n"), "", "YAML parse error");
    // A trailing comment is a comment (cv::FileStorage kept it as part of the value).
    EXPECT_EQ(refusal(replace(kMinimal, "path: /m.fcm", "path: /m.fcm   # the model")), "");
}

TEST(BoardFiles, MissingFile) {
    try {
        board::load_board("/no/such/board.yaml");
        FAIL();
    } catch (const BoardError& e) {
        EXPECT_STREQ(e.what(), "/no/such/board.yaml: board file not found");
    }
}

TEST(BoardFiles, OverridesAreValidated) {
    const fs::path f = write(temp_dir(), "o.yaml", kMinimal);
    auto b = board::load_board(
        f,
        {"camera.fps=60", "gpio.sim.script=start@t:1s", "control.modbus.allow=10.0.0.0/8, 192.168.1.7",
         "calibration.kc=[-0.1, 0.01]", "camera.sim.loop=yes"},
        data_lookup());
    EXPECT_DOUBLE_EQ(b.number("camera.fps"), 60.0);
    EXPECT_EQ(b.text("gpio.sim.script"), "start@t:1s");
    EXPECT_EQ(b.strings("control.modbus.allow"), (std::vector<std::string>{"10.0.0.0/8", "192.168.1.7"}));
    EXPECT_EQ(b.numbers("calibration.kc"), (std::vector<double>{-0.1, 0.01}));
    EXPECT_TRUE(b.boolean("camera.sim.loop"));
    auto refused = [&](const std::string& o, const std::string& what) {
        try {
            board::load_board(f, {o}, data_lookup());
            ADD_FAILURE() << "accepted " << o;
        } catch (const BoardError& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
        }
    };
    refused("camera.fps=0",
            "camera.fps: '0' is not allowed; expected a number in 0.1..1000 (in --set camera.fps=0)");
    refused("camera.colour=red", "camera.colour: unknown key");
    refused("camera.fps", "must be key=value");
    refused("camera.backend=usb", "one of libcamera, v4l2, sim");
    refused("tracker.au_limit=-0.5", "tracker.au_limit: '-0.5' is not allowed; expected a number in 0..10");
    // BoardConfig::set checks the same way.
    board::BoardConfig c;
    c.set("camera.pixel_format", "mjpeg");
    EXPECT_EQ(c.text("camera.pixel_format"), "mjpeg");
    EXPECT_THROW(c.set("camera.pixel_format", "rgb"), BoardError);
    EXPECT_THROW(c.set("downstream.rtu.baud", "12345"), BoardError);
    EXPECT_THROW(c.validate(), BoardError);  // no camera.backend
}

TEST(BoardFiles, EntriesRoundTripThroughSet) {
    const auto b = board::load_board(board::board_files_dir() / "cm4.yaml", {}, data_lookup());
    board::BoardConfig copy;
    for (const auto& [k, v] : b.entries()) copy.set(k, v);
    EXPECT_EQ(copy.entries(), b.entries());
    copy.validate();
}

TEST(BoardFactory, HostSimCameraAndGpioRunATake) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const auto b = board::load_board(board::board_files_dir() / "host-sim.yaml", {}, data_lookup());
    hal::VirtualClock clock;
    board::Devices d = board::make_devices(b, clock);
    auto& camera = d.camera;
    auto& gpio = d.gpio;
    EXPECT_EQ(camera->config().width, 720);
    EXPECT_EQ(gpio->led(), hal::LedState::off);
    EXPECT_EQ(gpio->press_count(), 0u);
    camera->start();
    hal::Frame f;
    std::vector<std::string> presses;
    std::uint64_t frames = 0;
    for (;;) {
        const auto st = camera->next(f, -1);
        if (st != hal::CaptureStatus::end_of_stream) {
            ASSERT_EQ(st, hal::CaptureStatus::ok) << camera->last_error();
            if (frames == 0) {
                EXPECT_EQ(f.source, "franck_00000");
            }
            ++frames;
        }
        while (auto e = gpio->poll_event())  // scripted presses are released at once; count the presses
            if (e->kind == hal::ButtonEvent::Kind::press) presses.push_back(e->origin + "@" + std::to_string(frames));
        if (st == hal::CaptureStatus::end_of_stream) break;
    }
    const auto n = hal::list_image_files(facecap::test::data_dir() / "talking_face/images").size();
    EXPECT_EQ(frames, n);
    EXPECT_EQ(presses, (std::vector<std::string>{"script:start@1", "script:stop@" + std::to_string(n)}));
    EXPECT_EQ(clock.monotonic_ns(), std::llround((n - 1) * 1e9 / 25));
    // A person presses (the daemon's control socket does this on the sim board).
    auto* sim = dynamic_cast<hal::SimGpio*>(gpio.get());
    ASSERT_NE(sim, nullptr);
    sim->press("socket");
    auto e = gpio->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->origin, "socket");
    EXPECT_EQ(e->presses, 3u);
}

TEST(BoardFactory, SyntheticSourceAndWrongBackend) {
    class Flat final : public hal::FrameGenerator {
      public:
        void configure(cv::Size) override {}
        bool generate(std::uint64_t i, cv::Mat& luma) override {
            luma.setTo(static_cast<int>(i));
            return i < 3;
        }
    };
    const fs::path f =
        write(temp_dir(), "s.yaml", replace(kMinimal, "    path: /frames\n", "    source: synthetic\n"));
    const auto b = board::load_board(f, {}, data_lookup());
    hal::VirtualClock clock;
    EXPECT_THROW(board::make_camera(b, clock), BoardError);  // synthetic, but no generator given
    auto cam = board::make_camera(b, clock, std::make_shared<Flat>());
    cam->start();
    hal::Frame fr;
    ASSERT_EQ(cam->next(fr, -1), hal::CaptureStatus::ok);
    ASSERT_EQ(cam->next(fr, -1), hal::CaptureStatus::ok);
    EXPECT_EQ(fr.luma.at<std::uint8_t>(5, 5), 1);
    EXPECT_EQ(fr.luma.size(), cv::Size(720, 576));
    const auto v =
        board::load_board(f, {"camera.backend=v4l2", "camera.device=/dev/video-none-such"}, data_lookup());
    try {
        board::make_camera(v, clock);
        FAIL();
    } catch (const hal::CameraError& e) {
        EXPECT_EQ(std::string(e.what()),
                  f.string() + ": v4l2 camera /dev/video-none-such: cannot open: No such file or directory");
    }
    const auto g = board::load_board(
        f, {"gpio.backend=gpiod", "gpio.chip=gpiochip-none", "gpio.button.line=4"}, data_lookup());
    EXPECT_THROW(board::make_gpio(g, clock), hal::GpioError);
}

TEST(BoardFiles, CameraControlKeys) {
    const fs::path f = write(temp_dir(), "c.yaml", kMinimal);
    auto b = board::load_board(f,
                               {"camera.backend=libcamera", "camera.auto_exposure=false", "camera.exposure_us=8000",
                                "camera.analogue_gain=2.5", "camera.frame_duration_us=[33333, 40000]",
                                "camera.hflip=true", "camera.rotation=180", "camera.sensor_mode=2028x1520:12"},
                               data_lookup());
    const hal::CameraControls c = board::camera_controls(b);
    EXPECT_FALSE(c.auto_exposure);
    EXPECT_EQ(c.exposure_us, 8000);
    EXPECT_DOUBLE_EQ(*c.analogue_gain, 2.5);
    EXPECT_EQ(c.frame_duration_min_us, 33333);
    EXPECT_EQ(c.frame_duration_max_us, 40000);
    EXPECT_TRUE(c.hflip);
    EXPECT_FALSE(c.vflip);
    EXPECT_EQ(c.rotation, 180);
    ASSERT_TRUE(c.sensor_mode);
    EXPECT_EQ(c.sensor_mode->width, 2028);
    EXPECT_EQ(c.sensor_mode->height, 1520);
    EXPECT_EQ(c.sensor_mode->bit_depth, 12);
    EXPECT_EQ(board::camera_config(b).controls.rotation, 180);
    const hal::CameraControls d = board::camera_controls(board::load_board(f, {}, data_lookup()));
    EXPECT_TRUE(d.auto_exposure);
    EXPECT_FALSE(d.exposure_us || d.analogue_gain || d.frame_duration_min_us || d.sensor_mode);

    auto refused = [&](const std::vector<std::string>& o, const std::string& what) {
        try {
            board::load_board(f, o, data_lookup());
            ADD_FAILURE() << "accepted " << o.back();
        } catch (const BoardError& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
    };
    refused({"camera.exposure_us=8000"}, "camera.exposure_us: is a manual setting: it needs camera.auto_exposure: false");
    refused({"camera.analogue_gain=0.5"}, "camera.analogue_gain: '0.5' is not allowed");
    refused({"camera.rotation=90"}, "camera.rotation");
    refused({"camera.frame_duration_us=[40000, 33333]"}, "the minimum is above the maximum");
    refused({"camera.frame_duration_us=[40000]"}, "camera.frame_duration_us");
    refused({"camera.auto_exposure=false", "camera.exposure_us=50000"}, "is longer than one frame at camera.fps");
    refused({"camera.auto_exposure=false", "camera.exposure_us=50000", "camera.frame_duration_us=[33333, 40000]"},
            "is longer than the longest frame");
    refused({"camera.backend=libcamera", "camera.sensor_mode=2028x"}, "expected WIDTHxHEIGHT or WIDTHxHEIGHT:BITS");
    refused({"camera.backend=libcamera", "camera.sensor_mode=2028x1520:99"}, "camera.sensor_mode");
    refused({"camera.frame_step=4"}, "camera.frame_step: needs camera.backend: libcamera");
    refused({"camera.backend=v4l2", "camera.max_frames=500"}, "camera.max_frames: needs camera.backend: libcamera");
    refused({"camera.paced=true"}, "camera.paced: needs camera.backend: libcamera");
}
