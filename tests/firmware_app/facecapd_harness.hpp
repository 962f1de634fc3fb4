// What the facecapd integration and soak tests share: the binaries, the fixture's model (trained once per
// build tree), the control socket and a UDP receiver of the daemon's packets.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "child_process.hpp"
#include "facecap/control/control_socket.hpp"
#include "facecap/downstream/packet.hpp"
#include "schema_decoder.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

namespace facecap::test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

inline const std::string kFacecapd = FACECAP_FACECAPD;
inline const std::string kFacecap = FACECAP_CLI;
inline const std::string kBoard = std::string(FACECAP_SOURCE_DIR) + "/board/boards/host-sim.yaml";

inline std::string hal_reply(const fs::path& sock, const std::string& line) {
    return control::control_socket_request(sock, line, 5000);
}

// Waits until the control socket answers and `state` contains `what`.
inline bool wait_state(const fs::path& sock, const std::string& what, std::chrono::seconds timeout = 120s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
        try {
            if (fs::exists(sock) && hal_reply(sock, "state").find(what) != std::string::npos) return true;
        } catch (const std::exception&) {
        }
        std::this_thread::sleep_for(50ms);
    }
    return false;
}

// The fixture's model, trained once per build tree (every test is its own process): under a lock, reused
// while facecapd still loads it.
inline fs::path cached_model(const fs::path& data) {
    const fs::path dir = FACECAP_TEST_MODEL_CACHE;
    fs::create_directories(dir);
    const fs::path model = dir / "talking_face.fcm";
    const int lock = ::open((dir / "lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    ::flock(lock, LOCK_EX);
    if (fs::exists(model)) {
        const auto check =
            test::run_command({kFacecapd, "--board", kBoard, "--set", "model.path=" + model.string(), "--set",
                               "camera.sim.path=" + (data / "images").string(), "--check-config"},
                              120s);
        if (check.exit_code != 0) fs::remove(model);
    }
    if (!fs::exists(model)) {
        // The same recipe as toolchain/run-main.sh: adapt every 20th of the first 500 frames, train.
        const fs::path fit = dir / "fit";
        fs::remove_all(fit);
        auto a = test::run_command({kFacecap, "adapt", "--sequence", data.string(), "--frames", "0:500:20",
                                    "--out", fit.string(), "--no-overlays"},
                                   900s);
        EXPECT_EQ(a.exit_code, 0) << a.output;
        auto t = test::run_command({kFacecap, "train", "--sequence", data.string(), "--fits", fit.string(),
                                    "--frames", "0:500:20", "--out", model.string()},
                                   900s);
        EXPECT_EQ(t.exit_code, 0) << t.output;
    }
    ::flock(lock, LOCK_UN);
    ::close(lock);
    return model;
}

// Receives the daemon's UDP packets on an ephemeral port.
class UdpReceiver {
  public:
    UdpReceiver() {
        fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
        socklen_t len = sizeof a;
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
        port_ = ntohs(a.sin_port);
        int big = 4 << 20;
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
        timeval tv{0, 100'000};
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        thread_ = std::thread([this] {
            std::uint8_t buf[65536];  // a schema datagram is a few KiB
            while (!stop_) {
                const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
                if (n <= 0) continue;
                const std::span<const std::uint8_t> bytes(buf, static_cast<std::size_t>(n));
                std::lock_guard lock(mu_);
                if (book_.add(bytes)) {  // a schema datagram (packet version 2)
                    ++schema_datagrams_;
                    continue;
                }
                auto p = book_.decode(bytes);  // version 1, or version 2 through its schema
                if (p)
                    packets_.push_back(*p);
                else
                    ++bad_;
            }
        });
    }
    ~UdpReceiver() {
        stop_ = true;
        thread_.join();
        ::close(fd_);
    }
    int port() const { return port_; }
    std::vector<downstream::ParamPacket> packets() {
        std::lock_guard lock(mu_);
        return packets_;
    }
    int bad() {
        std::lock_guard lock(mu_);
        return bad_;
    }
    int schema_datagrams() {
        std::lock_guard lock(mu_);
        return schema_datagrams_;
    }
    SchemaBook book() {
        std::lock_guard lock(mu_);
        return book_;
    }

  private:
    int fd_ = -1, port_ = 0, bad_ = 0, schema_datagrams_ = 0;
    SchemaBook book_;
    std::atomic<bool> stop_{false};
    std::mutex mu_;
    std::vector<downstream::ParamPacket> packets_;
    std::thread thread_;
};

// The fixture of the tests that run facecapd on host-sim: the model (FACECAP_MODEL, else trained once per
// build tree) and subsets of the Talking Face sequence, made once per test suite.
class DaemonTest : public ::testing::Test {
  protected:
    struct Subset {
        std::string name;
        int start, stop, step;
    };
    static void set_up_suite(const std::vector<Subset>& subsets) {
        if (!fs::exists(data_dir() / "talking_face/images/franck_00000.jpg")) return;
        suite_dir_ = new TempDir();
        const fs::path data = data_dir() / "talking_face";
        const char* m = std::getenv("FACECAP_MODEL");
        model_ = m && *m ? fs::path(m) : cached_model(data);
        for (const Subset& s : subsets)
            make_sequence_subset(data, fs::path(suite_dir_->path()) / s.name, s.start, s.stop, s.step);
    }
    static void TearDownTestSuite() {
        delete suite_dir_;
        suite_dir_ = nullptr;
    }
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
        ASSERT_TRUE(fs::exists(model_)) << model_;
    }
    static fs::path subset(const std::string& name) { return fs::path(suite_dir_->path()) / name / "images"; }

    // facecapd on host-sim with the fixture's model, private socket and ports, and `extra` arguments.
    std::vector<std::string> args(const fs::path& sessions, const fs::path& frames,
                                  const std::vector<std::string>& extra) const {
        std::vector<std::string> a = {kFacecapd,
                                      "--board",
                                      kBoard,
                                      "--sessions",
                                      sessions.string(),
                                      "--set",
                                      "model.path=" + model_.string(),
                                      "--set",
                                      "camera.sim.path=" + frames.string(),
                                      "--set",
                                      "gpio.sim.socket=" + tmp_.file("control.sock"),
                                      "--set",
                                      "downstream.modbus.enabled=false",
                                      "--set",
                                      "downstream.udp.enabled=false",
                                      "--set",
                                      "control.modbus.enabled=false",
                                      "--set",
                                      "models.dir=" + tmp_.file("models")};
        a.insert(a.end(), extra.begin(), extra.end());
        return a;
    }

    static inline TempDir* suite_dir_ = nullptr;
    static inline fs::path model_;
    TempDir tmp_;
};

}  // namespace facecap::test
