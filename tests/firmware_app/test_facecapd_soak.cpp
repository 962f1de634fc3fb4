// The soak test (issue 22): one virtual-time facecapd take of many frames from the looping sim camera while
// faults are injected: the downstream Modbus receiver is killed and restarted, slow, and never answering;
// the sessions disk is nearly full; control clients sit idle, flood, and send garbage. Everything is checked
// against counts made outside the daemon: the rows of frames.csv, the packets the test's receivers got and
// the frames the sim script lets the camera produce. Resident memory stays flat and the tracking thread's
// CPU time per tracked frame does not grow (no wall-clock threshold).
//
// FacecapdSoak.ShortRun (label slow) is part of the test command; FacecapdSoak.HundredThousandFrames (label
// soak) is run by hand, its figures are in docs/sessions.md ("Soak test").
#include <modbus.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/statvfs.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "downstream_test_util.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecapd_harness.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kModbusPeer = FACECAP_MODBUS_PEER;

// Resident memory (VmRSS, KiB) of a process.
std::uint64_t rss_kib(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6));
    return 0;
}

// CPU time (user + system, clock ticks) of the thread of a process with the name `comm`; nullopt if none.
std::optional<std::uint64_t> thread_cpu(pid_t pid, const std::string& comm) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
        std::ifstream f(e.path() / "stat");
        std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
        const auto open = s.find('('), close = s.rfind(')');
        if (open == std::string::npos || close == std::string::npos ||
            s.substr(open + 1, close - open - 1) != comm)
            continue;
        std::istringstream in(s.substr(close + 2));
        std::string field;
        std::uint64_t utime = 0, stime = 0;
        for (int i = 3; i <= 15 && in >> field; ++i) {
            if (i == 14) utime = std::stoull(field);
            if (i == 15) stime = std::stoull(field);
        }
        return utime + stime;
    }
    return std::nullopt;
}

std::optional<std::uint64_t> field(const std::string& line, const std::string& key) {
    const auto p = line.find(key + "=");
    if (p == std::string::npos) return std::nullopt;
    return std::stoull(line.substr(p + key.size() + 1));
}

// A downstream "receiver" that accepts connections and never answers (nor reads).
class SilentListener {
  public:
    explicit SilentListener(int port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        const int one = 1;
        ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        bound_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::listen(fd_, 16) == 0;
        timeval tv{0, 100'000};
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        thread_ = std::thread([this] {
            while (!stop_) {
                const int c = ::accept(fd_, nullptr, nullptr);
                if (c >= 0) held_.push_back(c);
            }
        });
    }
    ~SilentListener() {
        stop_ = true;
        thread_.join();
        for (int c : held_) ::close(c);
        ::close(fd_);
    }
    bool bound() const { return bound_; }
    std::size_t accepted() const { return held_.size(); }  // after the destructor's join only

  private:
    int fd_ = -1;
    bool bound_ = false;
    std::atomic<bool> stop_{false};
    std::vector<int> held_;
    std::thread thread_;
};

int tcp_connect(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

// Control clients that misbehave for as long as they live: idle connections held open (renewed every few
// seconds), a client flooding the status registers, garbage on the Modbus port and on the control socket.
class BadClients {
  public:
    BadClients(int control_port, fs::path socket) : port_(control_port), socket_(std::move(socket)) {
        threads_.emplace_back([this] { idle(); });
        threads_.emplace_back([this] { flood(); });
        threads_.emplace_back([this] { garbage(); });
    }
    ~BadClients() {
        stop_ = true;
        for (auto& t : threads_) t.join();
    }
    std::uint64_t flood_reads() const { return flood_reads_; }
    std::uint64_t garbage_sent() const { return garbage_sent_; }

  private:
    void idle() {
        while (!stop_) {
            std::vector<int> held;
            for (int i = 0; i < 6; ++i)
                if (const int fd = tcp_connect(port_); fd >= 0) held.push_back(fd);
            for (int i = 0; i < 30 && !stop_; ++i) std::this_thread::sleep_for(100ms);
            for (int fd : held) ::close(fd);
        }
    }
    void flood() {
        while (!stop_) {
            modbus_t* ctx = modbus_new_tcp("127.0.0.1", port_);
            modbus_set_response_timeout(ctx, 0, 200'000);
            if (modbus_connect(ctx) == 0) {
                std::uint16_t regs[22];
                for (int i = 0; i < 2000 && !stop_; ++i)
                    if (modbus_read_input_registers(ctx, 0, 22, regs) == 22) ++flood_reads_;
                modbus_close(ctx);
            } else {
                std::this_thread::sleep_for(50ms);
            }
            modbus_free(ctx);
        }
    }
    void garbage() {
        std::mt19937 rng(22);
        while (!stop_) {
            if (const int fd = tcp_connect(port_); fd >= 0) {
                std::string bytes(1 + rng() % 300, '\0');
                for (char& c : bytes) c = static_cast<char>(rng());
                if (rng() % 2)
                    bytes.replace(0, std::min<std::size_t>(7, bytes.size()), "\0\1\0\0\xff\xff\x01", 7);
                if (::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) > 0) ++garbage_sent_;
                ::close(fd);
            }
            try {
                std::string line(1 + rng() % 80, 'x');
                for (char& c : line) c = static_cast<char>(32 + rng() % 95);
                control::control_socket_request(socket_, rng() % 3 ? line : "take scene=\"\x1b[2J" + line, 500);
                ++garbage_sent_;
            } catch (const std::exception&) {
            }
            std::this_thread::sleep_for(20ms);
        }
    }

    int port_;
    fs::path socket_;
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> flood_reads_{0}, garbage_sent_{0};
    std::vector<std::thread> threads_;
};

// The downstream Modbus receiver through the phases of the run (fractions of the take's frames).
enum class Peer { up, killed, slow, silent };
struct Phase {
    double from;
    Peer peer;
    const char* name;
};
constexpr Phase kPhases[] = {
    {0.00, Peer::up, "up"},     {0.10, Peer::killed, "killed"}, {0.20, Peer::up, "restarted"},
    {0.35, Peer::slow, "slow"}, {0.50, Peer::silent, "silent"}, {0.65, Peer::up, "restarted"},
};
constexpr std::size_t kPhaseCount = sizeof kPhases / sizeof kPhases[0];

// The downstream Modbus receiver, one process (or silent listener) after the other on one port; each
// receiver process logs the writes it got to a file of its own.
class Receiver {
  public:
    Receiver(int port, fs::path dir) : port_(port), dir_(std::move(dir)) {}
    void become(Peer p) {
        peer_.reset();
        silent_.reset();
        if (p == Peer::up || p == Peer::slow) {
            logs_.push_back({dir_ / ("peer" + std::to_string(logs_.size()) + ".log"), p});
            std::vector<std::string> argv = {
                kModbusPeer,     "--log",   logs_.back().first.string(), "--port", std::to_string(port_),
                "--lifetime-ms", "36000000"};
            if (p == Peer::slow) argv.insert(argv.end(), {"--slow-ms", "2"});
            for (int attempt = 0; attempt < 50 && !peer_; ++attempt) {
                peer_ = std::make_unique<test::ChildProcess>(argv);
                const auto ready = peer_->read_line(10s);
                if (!ready || ready->rfind("READY", 0) != 0) {
                    peer_.reset();  // the port may linger for a moment after a kill
                    std::this_thread::sleep_for(100ms);
                }
            }
            ASSERT_TRUE(peer_) << "the Modbus peer did not start on port " << port_;
        } else if (p == Peer::silent) {
            silent_ = std::make_unique<SilentListener>(port_);
            ASSERT_TRUE(silent_->bound()) << "port " << port_;
        }
    }
    // kill -9 of a live receiver (or the silent one closed).
    void kill() {
        if (peer_) {
            peer_->signal(SIGKILL);
            peer_->wait(10s);
            ++kills_;
        }
        peer_.reset();
        silent_.reset();
    }
    int kills() const { return kills_; }  // of a live receiver
    // The log of each receiver process, in order, with its kind.
    const std::vector<std::pair<fs::path, Peer>>& logs() const { return logs_; }

  private:
    int port_;
    fs::path dir_;
    std::vector<std::pair<fs::path, Peer>> logs_;
    std::unique_ptr<test::ChildProcess> peer_;
    std::unique_ptr<SilentListener> silent_;
    int kills_ = 0;
};

// The frame numbers of the packets a receiver process logged (each a valid packet of the take).
std::vector<std::uint64_t> logged_frames(const fs::path& log, std::uint64_t frames,
                                         const test::SchemaBook& book) {
    std::vector<std::uint64_t> got;
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream f(line);
        int unit = 0, address = 0;
        std::string hex;
        f >> unit >> address >> hex;
        const auto p = book.decode(test::from_hex(hex));  // version 2 through the schema the UDP receiver got
        EXPECT_TRUE(p.has_value()) << log << ": " << line;
        EXPECT_TRUE(!p || p->frame_seq < frames) << log << ": " << line;
        if (p) got.push_back(p->frame_seq);
    }
    return got;
}

// A sample of the daemon while it runs.
struct Sample {
    std::uint64_t tracked = 0;
    std::uint64_t cpu_ticks = 0;  // the tracking thread's
    std::uint64_t rss_kib = 0;
};

// The tracking thread's CPU ticks per tracked frame between the samples at fractions a and b of the run.
double ticks_per_frame(const std::vector<Sample>& s, std::uint64_t frames, double a, double b) {
    auto at = [&](double f) {
        const auto want = static_cast<std::uint64_t>(f * static_cast<double>(frames));
        for (const Sample& x : s)
            if (x.tracked >= want) return x;
        return s.back();
    };
    const Sample x = at(a), y = at(b);
    if (y.tracked <= x.tracked) return -1;
    return static_cast<double>(y.cpu_ticks - x.cpu_ticks) / static_cast<double>(y.tracked - x.tracked);
}

// A sessions root on a small tmpfs left with `room` bytes free (root only; else none).
struct NearlyFullDisk {
    fs::path mnt;
    bool mounted = false;
    int error = 0;  // errno of the mount
    NearlyFullDisk(const fs::path& where, std::uint64_t room) : mnt(where) {
        fs::create_directories(mnt);
        const std::uint64_t size = room + (8u << 20);
        if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, ("size=" + std::to_string(size)).c_str()) != 0) {
            error = errno;
            return;
        }
        mounted = true;
        struct statvfs st {};
        ::statvfs(mnt.c_str(), &st);
        const std::uint64_t free = static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
        std::ofstream ballast(mnt / "ballast", std::ios::binary);
        const std::string mib(1u << 20, '\0');
        for (std::uint64_t left = free > room ? free - room : 0; left > 0;) {
            const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, mib.size()));
            ballast.write(mib.data(), static_cast<std::streamsize>(n));
            left -= n;
        }
    }
    ~NearlyFullDisk() {
        if (mounted) ::umount2(mnt.c_str(), MNT_DETACH);
    }
    std::uint64_t free_bytes() const {
        struct statvfs st {};
        ::statvfs(mnt.c_str(), &st);
        return static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
    }
};

// Bytes a row of frames.csv takes at most with the fixture's model (6 AUs), with room to spare.
constexpr std::uint64_t kRowBytes = 320;

class FacecapdSoak : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() {
        set_up_suite({{"every5", 0, 500, 5}});  // 100 frames, looped
        // No ground truth: the unit's path (host-sim's error measure keeps a score per frame of the take).
        if (suite_dir_) fs::remove_all(fs::path(suite_dir_->path()) / "every5" / "points");
    }
    void soak(std::uint64_t frames);
};

void FacecapdSoak::soak(std::uint64_t frames) {
    const auto wall0 = std::chrono::steady_clock::now();
    NearlyFullDisk disk(tmp_.file("mnt"), frames * kRowBytes + (4u << 20));
    const fs::path sessions = (disk.mounted ? disk.mnt : fs::path(tmp_.path())) / "sessions";
    if (!disk.mounted)
        std::printf("soak: cannot mount a tmpfs (%s): the disk-nearly-full fault is not injected\n",
                    std::strerror(disk.error));
    const std::uint64_t free_before = disk.mounted ? disk.free_bytes() : 0;
    const fs::path sock = tmp_.file("control.sock");
    const int modbus_port = test::free_tcp_port(), control_port = test::free_tcp_port();
    test::UdpReceiver udp;
    Receiver receiver(modbus_port, tmp_.path());
    receiver.become(Peer::up);

    const std::vector<std::string> argv = {
        test::kFacecapd,   "--board",
        test::kBoard,      "--sessions",
        sessions.string(), "--virtual-time",
        "--min-free-mib",  "1",
        "--set",           "model.path=" + model_.string(),
        "--set",           "camera.sim.path=" + subset("every5").string(),
        "--set",           "camera.sim.loop=true",
        "--set",           "gpio.sim.script=start@frame:0, stop@frame:" + std::to_string(frames),
        "--set",           "gpio.sim.socket=" + sock.string(),
        "--set",           "models.dir=" + tmp_.file("models"),
        "--set",           "downstream.modbus.enabled=true",
        "--set",           "downstream.modbus.port=" + std::to_string(modbus_port),
        "--set",           "downstream.modbus.timeout_ms=1000",
        "--set",           "downstream.udp.enabled=true",
        "--set",           "downstream.udp.port=" + std::to_string(udp.port()),
        "--set",           "control.modbus.enabled=true",
        "--set",           "control.modbus.port=" + std::to_string(control_port)};
    test::ChildProcess daemon(argv, tmp_.file("stderr.log"));

    // Watch the take: progress from the control socket, the tracking thread's CPU time, resident memory;
    // switch the receiver's phase; a well-behaved Modbus client reads the status registers now and then.
    std::vector<Sample> samples;
    std::size_t phase = 0;
    std::array<std::uint64_t, kPhaseCount> good_reads{}, good_polls{};
    std::optional<int> code;
    std::unique_ptr<BadClients> bad;
    auto next_good = std::chrono::steady_clock::now();
    const auto deadline = wall0 + std::chrono::seconds(120 + frames / 20);
    while (!(code = daemon.wait(100ms)) && std::chrono::steady_clock::now() < deadline) {
        std::string state;
        try {
            state = test::hal_reply(sock, "state");
        } catch (const std::exception&) {
            continue;  // not up yet
        }
        if (!bad) bad = std::make_unique<BadClients>(control_port, sock);
        const auto tracked = field(state, "frames_tracked");
        if (!tracked || state.find("state=tracking") == std::string::npos) continue;
        while (phase + 1 < kPhaseCount && *tracked >= kPhases[phase + 1].from * static_cast<double>(frames)) {
            ++phase;
            receiver.kill();
            receiver.become(kPhases[phase].peer);
        }
        // The tracking thread (named by the pipeline).
        if (const auto ticks = thread_cpu(daemon.pid(), "fcd-tracking"))
            samples.push_back({*tracked, *ticks, rss_kib(daemon.pid())});
        if (std::chrono::steady_clock::now() >= next_good) {
            next_good = std::chrono::steady_clock::now() + 200ms;
            ++good_polls[phase];
            modbus_t* ctx = modbus_new_tcp("127.0.0.1", control_port);
            modbus_set_response_timeout(ctx, 2, 0);
            std::uint16_t regs[22];
            if (modbus_connect(ctx) == 0 && modbus_read_input_registers(ctx, 0, 22, regs) == 22)
                ++good_reads[phase];
            modbus_close(ctx);
            modbus_free(ctx);
        }
    }
    const std::uint64_t flood_reads = bad ? bad->flood_reads() : 0,
                        garbage_sent = bad ? bad->garbage_sent() : 0;
    bad.reset();
    const std::string log = test::slurp(tmp_.file("stderr.log"));
    ASSERT_TRUE(code.has_value()) << "facecapd did not end within the deadline\n" << log.substr(0, 4000);
    EXPECT_EQ(*code, 0) << log.substr(0, 4000);
    receiver.kill();
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

    // Nothing recorded is lost: a row for every frame the script let the camera produce, in order.
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << log.substr(0, 4000);
    EXPECT_NE(test::slurp(dirs[0] / "manifest.yaml").find("status: closed"), std::string::npos);
    const auto rows = session::read_rows_file(dirs[0] / "frames.csv");
    ASSERT_EQ(rows.size(), frames);
    std::uint64_t tracked_rows = 0, dropped_rows = 0;
    for (std::uint64_t i = 0; i < rows.size(); ++i) {
        ASSERT_EQ(rows[i].seq, i);
        tracked_rows += rows[i].state == session::FrameState::Tracking;
        dropped_rows += rows[i].state == session::FrameState::Dropped;
    }
    EXPECT_EQ(dropped_rows, 0u) << "a virtual-time replay drops nothing";
    const std::string summary = test::slurp(dirs[0] / "summary.json");
    EXPECT_EQ(test::json_number(summary, "frames_captured"), static_cast<double>(frames)) << summary;
    EXPECT_EQ(test::json_number(summary, "frames_tracked"), static_cast<double>(tracked_rows)) << summary;

    // Every packet reached the UDP receiver (loopback, a large buffer), once, in order.
    for (auto until = std::chrono::steady_clock::now() + 30s;
         udp.packets().size() < frames && std::chrono::steady_clock::now() < until;)
        std::this_thread::sleep_for(20ms);
    const auto packets = udp.packets();
    EXPECT_EQ(udp.bad(), 0);
    ASSERT_EQ(packets.size(), frames);
    for (std::uint64_t i = 0; i < packets.size(); ++i) ASSERT_EQ(packets[i].frame_seq, i);

    // The Modbus receiver: what its incarnations logged, against what the daemon says it sent.
    // Every receiver process got its frames in order, each once; a slow but live one (the replay waits for
    // it) lost none between its first and its last.
    std::vector<std::uint64_t> got;
    const test::SchemaBook book = udp.book();
    for (const auto& [log_file, kind] : receiver.logs()) {
        const std::vector<std::uint64_t> part = logged_frames(log_file, frames, book);
        for (std::size_t i = 0; i < part.size(); ++i) {
            if (i > 0 || !got.empty()) {
                ASSERT_GT(part[i], i > 0 ? part[i - 1] : got.back()) << log_file << ": out of order or twice";
            }
        }
        for (std::size_t i = 1; i < part.size(); ++i)
            if (part[i] != part[i - 1] + 1)
                std::printf("soak: %s gap after its write %zu: frames %llu..%llu missing\n", log_file.c_str(),
                            i - 1, static_cast<unsigned long long>(part[i - 1] + 1),
                            static_cast<unsigned long long>(part[i] - 1));
        // Its first write ends the sender's down state (the peer before it was killed): packets offered while
        // that write is on its way are not waited for. From then on the replay waits.
        if (kind == Peer::slow) {
            ASSERT_GE(part.size(), 2u) << "the slow receiver got nothing";
            EXPECT_EQ(part.back() - part[1] + 1, part.size() - 1)
                << "frames lost to a slow receiver\n"
                << test::slurp(dirs[0] / "events.log") << log.substr(0, 6000);
        }
        got.insert(got.end(), part.begin(), part.end());
    }
    ASSERT_NE(summary.find("\"modbus_tcp\": {\"sent\": "), std::string::npos) << summary;
    const double modbus_sent = std::stod(summary.substr(summary.find("\"modbus_tcp\": {\"sent\": ") +
                                                        std::strlen("\"modbus_tcp\": {\"sent\": ")));
    // A write the peer logged may miss its answer when the peer is killed: at most one per kill.
    EXPECT_GE(static_cast<double>(got.size()), modbus_sent);
    EXPECT_LE(static_cast<double>(got.size()), modbus_sent + receiver.kills());
    EXPECT_LT(got.size(), frames) << "the outages lost no frame?";
    ASSERT_FALSE(got.empty());
    EXPECT_EQ(got.back(), frames - 1) << "the daemon did not come back to the restarted receiver";

    // Control: a well-behaved client got answers in every phase despite the idle, flooding and garbage ones.
    for (std::size_t k = 0; k < kPhaseCount; ++k)
        EXPECT_GT(good_reads[k], 0u) << "no status read in phase " << k << " (" << kPhases[k].name << ")";

    // Flat memory and no slow-down of tracking.
    ASSERT_GE(samples.size(), 10u);
    const Sample& first = samples.front();
    Sample end = samples.back();
    const double start_ticks = ticks_per_frame(samples, frames, 0.02, 0.12),
                 end_ticks = ticks_per_frame(samples, frames, 0.90, 1.00);
    const double ratio = end_ticks / start_ticks;
    std::uint64_t rss_start = first.rss_kib;
    for (const Sample& s : samples)
        if (s.tracked <= frames / 10) rss_start = s.rss_kib;  // resident memory at 10 % of the take
    std::string rss_by_tenth;                                 // resident memory after each tenth of the take
    for (int k = 1; k <= 10; ++k) {
        std::uint64_t v = 0;
        for (const Sample& x : samples)
            if (x.tracked <= frames * static_cast<std::uint64_t>(k) / 10) v = x.rss_kib;
        rss_by_tenth += (k > 1 ? " " : "") + std::to_string(v);
    }
    std::uint64_t peak_first = 0, peak_second = 0;  // of the first half of the take and of the second
    for (const Sample& x : samples)
        (x.tracked <= frames / 2 ? peak_first : peak_second) =
            std::max(x.tracked <= frames / 2 ? peak_first : peak_second, x.rss_kib);
    std::uint64_t good_total = 0, polls_total = 0;
    for (std::size_t k = 0; k < kPhaseCount; ++k) good_total += good_reads[k], polls_total += good_polls[k];
    std::printf(
        "soak: %llu frames in %.0f s: rows %zu (tracked %llu), udp packets %zu, modbus receiver got %zu "
        "(daemon "
        "sent %.0f, %d kills); status reads %llu/%llu while the bad clients flooded %llu reads and sent %llu "
        "garbage messages; free disk %llu -> %llu bytes; RSS at 10 %% %llu KiB, at the end %llu KiB; "
        "tracking "
        "CPU per frame %.3f ms (2-12 %%) -> %.3f ms (90-100 %%), ratio %.3f; RSS KiB after each tenth: %s, "
        "peak of each half %llu, %llu\n",
        static_cast<unsigned long long>(frames), wall_s, rows.size(),
        static_cast<unsigned long long>(tracked_rows), packets.size(), got.size(), modbus_sent,
        receiver.kills(), static_cast<unsigned long long>(good_total),
        static_cast<unsigned long long>(polls_total), static_cast<unsigned long long>(flood_reads),
        static_cast<unsigned long long>(garbage_sent), static_cast<unsigned long long>(free_before),
        static_cast<unsigned long long>(disk.mounted ? disk.free_bytes() : 0),
        static_cast<unsigned long long>(rss_start), static_cast<unsigned long long>(end.rss_kib),
        start_ticks * 1000.0 / static_cast<double>(::sysconf(_SC_CLK_TCK)),
        end_ticks * 1000.0 / static_cast<double>(::sysconf(_SC_CLK_TCK)), ratio, rss_by_tenth.c_str(),
        static_cast<unsigned long long>(peak_first), static_cast<unsigned long long>(peak_second));
    // Resident memory swings by a few MiB as control clients and receivers come and go; a leak would make
    // the second half's peak the higher one: it stays within 4 MiB of the first half's.
    EXPECT_LE(peak_second, peak_first + 4096)
        << "resident memory grew (KiB after each tenth: " << rss_by_tenth << ")";
    // CPU time per tracked frame of the last 10 % within 1.5 times that of the first 10 % (after 2 %): the
    // VM's speed drifts by up to 40 % with the other work on the machine.
    EXPECT_GT(start_ticks, 0);
    EXPECT_LE(ratio, 1.5);
}

}  // namespace

TEST_F(FacecapdSoak, ShortRun) {
    soak(20000);
}

TEST_F(FacecapdSoak, HundredThousandFrames) {
    soak(100000);
}
