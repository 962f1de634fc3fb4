// `facecapd --check-config`: the checks through the probe seam (what each probe is asked, how a failure is
// reported, --offline opening nothing), and the HAL probes on this machine (no camera, no GPIO chip).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "check_config.hpp"
#include "child_process.hpp"
#include "facecap/hal/exit_code.hpp"
#include "facecap/hal/image_io.hpp"

using namespace facecap;
using namespace facecap::daemon;
namespace fs = std::filesystem;

namespace {

const std::string kBoards = std::string(FACECAP_SOURCE_DIR) + "/board/boards/";

DaemonConfig resolve(const std::string& board, std::vector<std::string> overrides = {}) {
    DaemonArgs a;
    a.board_file = board;
    a.overrides = std::move(overrides);
    return resolve_config(a);
}

// The report as printed, and the exit code.
std::pair<int, std::string> report(const std::vector<CheckLine>& lines, const CheckOptions& o) {
    char* buf = nullptr;
    std::size_t size = 0;
    std::FILE* f = open_memstream(&buf, &size);
    const int rc = print_check_report(lines, o, f);
    std::fclose(f);
    std::string text(buf, size);
    std::free(buf);
    return {rc, text};
}

const CheckLine& line_of(const std::vector<CheckLine>& lines, const std::string& part) {
    for (const auto& l : lines)
        if (l.part == part) return l;
    static const CheckLine none{"(none)", CheckOutcome::failed, "no such line"};
    ADD_FAILURE() << "no '" << part << "' line";
    return none;
}

// Probes that record what they were asked and answer as told.
struct FakeProbes {
    std::vector<std::string> asked;
    std::string camera_error, gpio_error, serial_error;
    DeviceProbes probes() {
        return {[this](const board::BoardConfig& b) {
                    asked.push_back("camera " + b.text("camera.backend") + " '" +
                                    b.text_or("camera.device", "") + "'");
                    if (!camera_error.empty()) throw std::runtime_error(camera_error);
                    return std::string("camera found");
                },
                [this](const board::BoardConfig& b) {
                    asked.push_back("gpio " + b.text("gpio.chip") + " " +
                                    std::to_string(b.integer("gpio.button.line")) + " " +
                                    std::to_string(b.integer("gpio.led.line")));
                    if (!gpio_error.empty()) throw std::runtime_error(gpio_error);
                    return std::string("lines requested");
                },
                [this](const std::string& device) {
                    asked.push_back("serial " + device);
                    if (!serial_error.empty()) throw std::runtime_error(serial_error);
                    return std::string("serial found");
                }};
    }
};

bool gpio_or_camera_hardware_present() {
    for (const char* p : {"/dev/gpiochip0", "/dev/video0", "/dev/media0"})
        if (fs::exists(p)) return true;
    return false;
}

}  // namespace

TEST(FacecapdCheck, ProbesAreAskedForTheDevicesTheBoardNames) {
    FakeProbes fake;
    const DaemonConfig cfg = resolve(kBoards + "cm4.yaml");
    const auto lines = check_config(cfg, {}, fake.probes());
    ASSERT_EQ(fake.asked.size(), 3u);
    EXPECT_EQ(fake.asked[0], "camera v4l2 '/dev/video0'");
    EXPECT_EQ(fake.asked[1], "gpio pinctrl-bcm2711 22 23");
    EXPECT_EQ(fake.asked[2], "serial /dev/ttyAMA1");
    EXPECT_EQ(line_of(lines, "camera").outcome, CheckOutcome::ok);
    EXPECT_EQ(line_of(lines, "camera").detail, "camera found");
    EXPECT_EQ(line_of(lines, "gpio").outcome, CheckOutcome::ok);
    EXPECT_EQ(line_of(lines, "rtu").outcome, CheckOutcome::ok);
}

TEST(FacecapdCheck, AFailedProbeIsNamedAndFailsTheCheck) {
    FakeProbes fake;
    fake.gpio_error = "gpio chip pinctrl-bcm2711: cannot open: No such file or directory";
    const auto lines = check_config(resolve(kBoards + "rpi4.yaml"), {}, fake.probes());
    EXPECT_EQ(line_of(lines, "camera").outcome, CheckOutcome::ok);
    EXPECT_EQ(line_of(lines, "gpio").outcome, CheckOutcome::failed);
    EXPECT_EQ(line_of(lines, "gpio").detail, fake.gpio_error);
    const auto [rc, text] = report(lines, {});
    EXPECT_EQ(rc, kExitFailure);
    EXPECT_NE(text.find("  gpio       FAILED      " + fake.gpio_error + "\n"), std::string::npos) << text;
    EXPECT_NE(text.find("facecapd: configuration FAILED: gpio (not checked: downstream)\n"),
              std::string::npos)
        << text;
    EXPECT_EQ(text.find("configuration OK"), std::string::npos) << text;
}

TEST(FacecapdCheck, OfflineOpensNoDeviceAndSaysSo) {
    FakeProbes fake;
    fake.camera_error = fake.gpio_error = fake.serial_error = "must not be asked";
    const CheckOptions offline{true};
    const auto lines = check_config(resolve(kBoards + "cm4.yaml"), offline, fake.probes());
    EXPECT_TRUE(fake.asked.empty());
    for (const char* part : {"camera", "gpio", "rtu"}) {
        EXPECT_EQ(line_of(lines, part).outcome, CheckOutcome::not_checked) << part;
        EXPECT_NE(line_of(lines, part).detail.find("--offline"), std::string::npos) << part;
    }
    const auto [rc, text] = report(lines, offline);
    EXPECT_NE(text.find("not checked: camera, gpio, rtu"), std::string::npos) << text;
}

// A unit with no model yet passes (the daemon starts and waits); a file that is not a model fails, named.
TEST(FacecapdCheck, NoModelIsANoteABrokenModelFails) {
    FakeProbes fake;
    test::TempDir dir;
    const CheckOptions offline{true};
    const auto none = check_config(resolve(kBoards + "rpi4.yaml", {"model.path=" + dir.file("default.fcm")}),
                                   offline, fake.probes());
    const CheckLine& note = line_of(none, "model");
    EXPECT_EQ(note.outcome, CheckOutcome::note);
    EXPECT_NE(
        note.detail.find("no model installed (model.path " + dir.file("default.fcm") + ": no such file)"),
        std::string::npos)
        << note.detail;
    EXPECT_NE(note.detail.find("the daemon will start and wait for one"), std::string::npos) << note.detail;
    EXPECT_NE(note.detail.find("/var/lib/facecap/models"), std::string::npos) << note.detail;  // models.dir
    const auto [rc, text] = report(none, offline);
    EXPECT_EQ(rc, kExitOk);
    EXPECT_NE(text.find("  model      NOTE        no model installed"), std::string::npos) << text;

    std::ofstream(dir.file("default.fcm")) << "not a model bundle";
    const auto broken = check_config(
        resolve(kBoards + "rpi4.yaml", {"model.path=" + dir.file("default.fcm")}), offline, fake.probes());
    EXPECT_EQ(line_of(broken, "model").outcome, CheckOutcome::failed);
    EXPECT_NE(line_of(broken, "model").detail.find("model.path: " + dir.file("default.fcm")),
              std::string::npos)
        << line_of(broken, "model").detail;
    EXPECT_EQ(report(broken, offline).first, kExitFailure);
}

// The Pi boards open the control server to the studio's network through the default allow-list (OK); an
// allow-list that admits every address is a WARNING unless the server listens on loopback only.
TEST(FacecapdCheck, ControlServerOpenToEveryAddressIsAWarning) {
    FakeProbes fake;
    const CheckOptions offline{true};
    const CheckLine ok =
        line_of(check_config(resolve(kBoards + "rpi4.yaml"), offline, fake.probes()), "control");
    EXPECT_EQ(ok.outcome, CheckOutcome::ok) << ok.detail;
    EXPECT_EQ(ok.detail,
              "Modbus control server on 0.0.0.0:1502, clients from control.modbus.allow [ 127.0.0.0/8, "
              "10.0.0.0/8, 172.16.0.0/12, 192.168.0.0/16, 169.254.0.0/16 ]");
    for (const char* setting : {"control.modbus.allow=", "control.modbus.allow=192.168.1.0/24, 0.0.0.0/0"}) {
        const auto lines = check_config(resolve(kBoards + "rpi4.yaml", {setting}), offline, fake.probes());
        const CheckLine& w = line_of(lines, "control");
        EXPECT_EQ(w.outcome, CheckOutcome::warning) << setting;
        EXPECT_NE(w.detail.find("Modbus control server on 0.0.0.0:1502 admits every address"),
                  std::string::npos)
            << w.detail;
        EXPECT_NE(w.detail.find("narrow it to the studio's subnet"), std::string::npos) << w.detail;
        const auto [rc, text] = report(lines, offline);
        EXPECT_EQ(rc, kExitOk);  // a warning, not a failure
        EXPECT_NE(text.find("  control    WARNING     "), std::string::npos) << text;
    }
    const auto loopback = check_config(
        resolve(kBoards + "rpi4.yaml", {"control.modbus.allow=", "control.modbus.bind=127.0.0.1"}), offline,
        fake.probes());
    EXPECT_EQ(line_of(loopback, "control").outcome, CheckOutcome::ok);
    const auto off = check_config(resolve(kBoards + "rpi4.yaml", {"control.modbus.enabled=false"}), offline,
                                  fake.probes());
    EXPECT_EQ(line_of(off, "control").outcome, CheckOutcome::ok);
}

// This machine has no camera and no GPIO chip: the HAL probes of the Pi 4 board name both and fail.
TEST(FacecapdCheck, HalProbesOfThePi4BoardNameTheMissingCameraAndChip) {
    if (gpio_or_camera_hardware_present()) GTEST_SKIP() << "this machine has a GPIO chip or camera node";
    const auto lines = check_config(resolve(kBoards + "rpi4.yaml"), {}, hal_probes());
    const CheckLine& camera = line_of(lines, "camera");
    EXPECT_EQ(camera.outcome, CheckOutcome::failed);
    EXPECT_NE(camera.detail.find("libcamera"), std::string::npos) << camera.detail;
    EXPECT_NE(camera.detail.find("no camera"), std::string::npos) << camera.detail;
    const CheckLine& gpio = line_of(lines, "gpio");
    EXPECT_EQ(gpio.outcome, CheckOutcome::failed);
    EXPECT_NE(gpio.detail.find("gpio chip pinctrl-bcm2711"), std::string::npos) << gpio.detail;
    EXPECT_EQ(report(lines, {}).first, kExitFailure);

    const auto cm4 = check_config(resolve(kBoards + "cm4.yaml"), {}, hal_probes());
    EXPECT_NE(line_of(cm4, "camera").detail.find("/dev/video0"), std::string::npos);
    EXPECT_NE(line_of(cm4, "rtu").detail.find("/dev/ttyAMA1"), std::string::npos);
    EXPECT_EQ(line_of(cm4, "rtu").outcome, CheckOutcome::failed);
}

// The sim board's devices open through the same probes.
TEST(FacecapdCheck, HalProbesOfTheSimBoardPass) {
    test::TempDir dir;
    fs::create_directories(dir.file("frames"));
    hal::write_pgm(dir.file("frames") + "/f_00000.pgm", cv::Mat(576, 720, CV_8UC1, cv::Scalar(90)));
    const auto lines = check_config(
        resolve(kBoards + "host-sim.yaml", {"camera.sim.path=" + dir.file("frames")}), {}, hal_probes());
    EXPECT_EQ(line_of(lines, "camera").outcome, CheckOutcome::ok) << line_of(lines, "camera").detail;
    EXPECT_NE(line_of(lines, "camera").detail.find("720x576"), std::string::npos);
    EXPECT_EQ(line_of(lines, "gpio").outcome, CheckOutcome::ok) << line_of(lines, "gpio").detail;
    EXPECT_EQ(report(lines, {}).first, kExitOk);  // no model at model.path: a note, not a failure
}
