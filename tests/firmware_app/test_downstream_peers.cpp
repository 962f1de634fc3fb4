// Integration tests of the downstream transports against real peers on loopback: a libmodbus server, a
// pymodbus 3.0 server (TCP and RTU over a socat pseudo-terminal pair), a UDP listener running the decoder
// printed in docs/protocol.md, and mbpoll against the control server; with the peer absent, killed, restarted
// and slow.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <functional>
#include <mutex>
#include <sstream>
#include <thread>

#include "child_process.hpp"
#include "downstream_test_util.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/modbus_client.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "facecap/downstream/udp_sender.hpp"

namespace ds = facecap::downstream;
using facecap::test::canonical;
using facecap::test::ChildProcess;
using facecap::test::make_packet;
using facecap::test::TempDir;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kSourceDir = FACECAP_SOURCE_DIR;
const std::string kPython = "/usr/bin/python3";  // Debian's python3 with python3-pymodbus
const std::string kPymodbusPeer = kSourceDir + "/tests/firmware_app/pymodbus_peer.py";
const std::string kDocDecoder = kSourceDir + "/tests/firmware_app/doc_decoder.py";
constexpr auto kFramePeriod = 40ms;  // 25 fps

// ---- peers ----

struct Peer {
    std::unique_ptr<ChildProcess> process;
    int port = 0;
};

Peer start_peer(const std::vector<std::string>& argv, const std::string& stderr_path) {
    Peer peer;
    peer.process = std::make_unique<ChildProcess>(argv, stderr_path);
    const auto line = peer.process->read_line(20s);
    if (!line || line->rfind("READY ", 0) != 0) {
        ADD_FAILURE() << "peer " << argv[0] << " " << (argv.size() > 1 ? argv[1] : "")
                      << " did not start; stderr:\n"
                      << facecap::test::read_text_file(stderr_path);
        return peer;
    }
    peer.port = std::stoi(line->substr(6));
    return peer;
}

Peer start_libmodbus_peer(const TempDir& dir, const std::string& log, int port = 0, int slow_ms = 0) {
    return start_peer({FACECAP_MODBUS_PEER, "--log", dir.file(log), "--port", std::to_string(port),
                       "--slow-ms", std::to_string(slow_ms), "--lifetime-ms", "30000"},
                      dir.file(log + ".stderr"));
}

Peer start_pymodbus_tcp(const TempDir& dir, const std::string& log, int unit, int slow_ms = 0) {
    return start_peer({kPython, kPymodbusPeer, "tcp", "--port", "0", "--unit", std::to_string(unit), "--log",
                       dir.file(log), "--slow-ms", std::to_string(slow_ms), "--lifetime", "30"},
                      dir.file(log + ".stderr"));
}

int free_loopback_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
}

// ---- what the peers logged: "<unit> <address> <hex>" per register write ----

struct LoggedWrite {
    int unit = -1;
    int address = -1;
    std::vector<std::uint8_t> bytes;
};

std::vector<LoggedWrite> read_log(const std::string& path) {
    std::vector<LoggedWrite> writes;
    std::istringstream lines(facecap::test::read_text_file(path));
    std::string line;
    while (std::getline(lines, line)) {
        std::istringstream fields(line);
        LoggedWrite w;
        std::string hex;
        fields >> w.unit >> w.address >> hex;
        w.bytes = facecap::test::from_hex(hex);
        writes.push_back(std::move(w));
    }
    return writes;
}

// Each write must be one whole packet at `base` for `unit`, identical to the recorded frame, in increasing
// frame order. Returns the frame numbers.
std::vector<std::uint64_t> check_writes(const std::vector<LoggedWrite>& writes, int unit, int base,
                                        const std::vector<ds::ParamPacket>& record) {
    std::vector<std::uint64_t> seqs;
    for (const LoggedWrite& w : writes) {
        EXPECT_EQ(w.unit, unit);
        EXPECT_EQ(w.address, base);
        std::string error;
        const auto packet = ds::decode(w.bytes, &error);
        if (!packet) {
            ADD_FAILURE() << "peer received an invalid packet: " << error;
            continue;
        }
        if (packet->frame_seq >= record.size()) {
            ADD_FAILURE() << "peer received frame " << packet->frame_seq << " that was never produced";
            continue;
        }
        EXPECT_EQ(w.bytes, ds::encode(record[packet->frame_seq])) << "frame " << packet->frame_seq;
        if (!seqs.empty()) {
            EXPECT_GT(packet->frame_seq, seqs.back()) << "out of order";
        }
        seqs.push_back(packet->frame_seq);
    }
    return seqs;
}

std::vector<std::uint64_t> all_frames(std::uint64_t n) {
    std::vector<std::uint64_t> v(n);
    for (std::uint64_t i = 0; i < n; ++i) v[i] = i;
    return v;
}

// ---- a transport wrapper that remembers which frames were acknowledged ----

struct Acknowledged {
    std::mutex mu;
    std::vector<std::uint64_t> seqs;
    std::vector<std::uint64_t> get() {
        std::lock_guard lock(mu);
        return seqs;
    }
};

class RecordingTransport final : public ds::Transport {
  public:
    RecordingTransport(std::unique_ptr<ds::Transport> inner, std::shared_ptr<Acknowledged> acked)
        : inner_(std::move(inner)), acked_(std::move(acked)) {}
    std::string name() const override { return inner_->name(); }
    bool connect() override { return inner_->connect(); }
    void disconnect() override { inner_->disconnect(); }
    bool connected() const override { return inner_->connected(); }
    bool send(const std::vector<std::uint8_t>& bytes) override {
        if (!inner_->send(bytes)) return false;
        std::lock_guard lock(acked_->mu);
        acked_->seqs.push_back(ds::decode(bytes)->frame_seq);
        return true;
    }
    std::string last_error() const override { return inner_->last_error(); }

  private:
    std::unique_ptr<ds::Transport> inner_;
    std::shared_ptr<Acknowledged> acked_;
};

// ---- the producer: a 25 fps "tracker" that records every frame and offers it to every transport ----

struct Session {
    std::vector<ds::ParamPacket> record;  // stands for the session recording: every frame produced
    Clock::duration longest_offer{};
    double seconds = 0;
};

// `events` run on their own thread at the given frame's time (kill or restart a peer), never in the producer.
Session run_session(int frames, const std::vector<ds::SenderThread*>& senders,
                    std::vector<std::pair<int, std::function<void()>>> events = {}) {
    Session session;
    const auto start = Clock::now();
    std::thread operator_thread([&] {
        for (auto& [frame, action] : events) {
            std::this_thread::sleep_until(start + frame * kFramePeriod);
            action();
        }
    });
    for (int i = 0; i < frames; ++i) {
        std::this_thread::sleep_until(start + i * kFramePeriod);
        const ds::ParamPacket packet = make_packet(static_cast<std::uint64_t>(i));
        session.record.push_back(packet);
        const auto image = ds::encode(packet);
        for (ds::SenderThread* sender : senders) {
            const auto t0 = Clock::now();
            sender->offer_encoded(image);
            session.longest_offer = std::max(session.longest_offer, Clock::now() - t0);
        }
    }
    session.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    operator_thread.join();
    return session;
}

void print_stats(const std::string& what, const ds::SenderStats& s, const Session& session) {
    std::printf(
        "[ %s ] offered %llu sent %llu lost %llu decimated %llu connects %llu connect_failures %llu; "
        "session %.2f s, longest offer %.1f us\n",
        what.c_str(), static_cast<unsigned long long>(s.offered), static_cast<unsigned long long>(s.sent),
        static_cast<unsigned long long>(s.lost), static_cast<unsigned long long>(s.decimated),
        static_cast<unsigned long long>(s.connects), static_cast<unsigned long long>(s.connect_failures),
        session.seconds, std::chrono::duration<double, std::micro>(session.longest_offer).count());
}

std::unique_ptr<ds::Transport> tcp_client(int port, int unit, int base,
                                          std::chrono::milliseconds timeout = 1000ms) {
    ds::ModbusTcpConfig c;
    c.host = "127.0.0.1";
    c.port = port;
    c.unit_id = unit;
    c.base_register = base;
    c.response_timeout = timeout;
    return std::make_unique<ds::ModbusTcpClient>(c);
}

ds::SenderConfig fast_backoff() {
    ds::SenderConfig c;
    c.queue_capacity = 8;
    c.backoff_initial = 50ms;
    c.backoff_max = 200ms;
    c.drain_timeout = 2000ms;
    return c;
}

}  // namespace

// ---- every packet of a 25 fps session, in order, valid ----

TEST(DownstreamPeers, LibmodbusServerGetsEveryPacketInOrder) {
    TempDir dir;
    Peer peer = start_libmodbus_peer(dir, "libmodbus.log");
    ASSERT_GT(peer.port, 0);
    ds::SenderThread sender(tcp_client(peer.port, 1, 100), fast_backoff());
    const Session session = run_session(50, {&sender});
    sender.stop();
    const auto s = sender.stats();
    print_stats(sender.name(), s, session);
    EXPECT_EQ(s.sent, 50u);
    EXPECT_EQ(s.lost, 0u);
    EXPECT_EQ(check_writes(read_log(dir.file("libmodbus.log")), 1, 100, session.record), all_frames(50));
}

TEST(DownstreamPeers, PymodbusServerGetsEveryPacketInOrder) {
    TempDir dir;
    Peer peer = start_pymodbus_tcp(dir, "pymodbus.log", 7);
    ASSERT_GT(peer.port, 0);
    ds::SenderThread sender(tcp_client(peer.port, 7, 0), fast_backoff());
    const Session session = run_session(50, {&sender});
    sender.stop();
    const auto s = sender.stats();
    print_stats(sender.name(), s, session);
    EXPECT_EQ(s.sent, 50u);
    EXPECT_EQ(s.lost, 0u);
    EXPECT_EQ(check_writes(read_log(dir.file("pymodbus.log")), 7, 0, session.record), all_frames(50));

    // The documented decoder reads the same registers to the same values.
    const auto decoded =
        facecap::test::run_command({kPython, kDocDecoder, "log", dir.file("pymodbus.log")}, 20s);
    ASSERT_EQ(decoded.exit_code, 0) << decoded.output;
    std::string expected;
    for (const auto& p : session.record) expected += canonical(p) + "\n";
    EXPECT_EQ(decoded.output, expected);
}

TEST(DownstreamPeers, UdpListenerDecodesEveryDatagramWithTheDocumentedDecoder) {
    TempDir dir;
    Peer listener = start_peer({kPython, kDocDecoder, "udp", "--count", "50", "--lifetime", "20"},
                               dir.file("udp.stderr"));
    ASSERT_GT(listener.port, 0);
    ds::SenderThread sender(std::make_unique<ds::UdpSender>(ds::UdpConfig{"127.0.0.1", listener.port}));
    const Session session = run_session(50, {&sender});
    sender.stop();
    print_stats(sender.name(), sender.stats(), session);
    for (int i = 0; i < 50; ++i) {
        const auto line = listener.process->read_line(10s);
        ASSERT_TRUE(line) << "datagram " << i << " not decoded";
        EXPECT_EQ(*line, canonical(session.record[static_cast<std::size_t>(i)]));
    }
    EXPECT_EQ(listener.process->read_line(10s), "DONE 50");
    EXPECT_EQ(sender.stats().sent, 50u);
}

TEST(DownstreamPeers, DocumentedDecoderReadsTheDocumentedExample) {
    const auto docs = facecap::test::read_text_file(kSourceDir + "/docs/protocol.md");
    auto bytes = facecap::test::docs_example_bytes(docs);
    ASSERT_EQ(bytes.size(), ds::kPacketSize);
    const auto good =
        facecap::test::run_command({kPython, kDocDecoder, "hex", facecap::test::to_hex(bytes)}, 20s);
    EXPECT_EQ(good.output, canonical(facecap::test::docs_example_packet()) + "\n");
    bytes[50] ^= 0x40;  // scale damaged in transit
    const auto bad =
        facecap::test::run_command({kPython, kDocDecoder, "hex", facecap::test::to_hex(bytes)}, 20s);
    EXPECT_EQ(bad.output.rfind("ERROR CRC mismatch", 0), 0u) << bad.output;
}

// ---- RTU over a pseudo-terminal pair, decimated to the configured rate ----

TEST(DownstreamPeers, RtuThroughAPseudoTerminalToPymodbusAtTheConfiguredRate) {
    TempDir dir;
    const std::string server_end = dir.file("tty_server"), client_end = dir.file("tty_client");
    ChildProcess socat({"socat", "pty,raw,echo=0,link=" + server_end, "pty,raw,echo=0,link=" + client_end},
                       dir.file("socat.stderr"));
    struct stat st {};
    for (int i = 0; i < 200 && (::stat(server_end.c_str(), &st) != 0 || ::stat(client_end.c_str(), &st) != 0);
         ++i)
        std::this_thread::sleep_for(25ms);
    ASSERT_EQ(::stat(client_end.c_str(), &st), 0)
        << "socat made no pty pair: " << facecap::test::read_text_file(dir.file("socat.stderr"));
    Peer peer = start_peer({kPython, kPymodbusPeer, "rtu", "--device", server_end, "--unit", "5", "--log",
                            dir.file("rtu.log"), "--lifetime", "30"},
                           dir.file("rtu.stderr"));
    ASSERT_TRUE(peer.process);

    ds::ModbusRtuConfig rtu;
    rtu.device = client_end;
    rtu.baud = 115200;
    rtu.unit_id = 5;
    rtu.base_register = 10;
    rtu.response_timeout = 500ms;
    auto acked = std::make_shared<Acknowledged>();
    ds::SenderConfig config = fast_backoff();
    config.max_rate_hz = 10;  // below the 29/s recommended for 115200 baud, so decimation shows at 25 fps
    ds::SenderThread sender(
        std::make_unique<RecordingTransport>(std::make_unique<ds::ModbusRtuClient>(rtu), acked), config);
    const Session session = run_session(50, {&sender});
    sender.stop();
    const auto s = sender.stats();
    print_stats(sender.name(), s, session);

    const auto received = check_writes(read_log(dir.file("rtu.log")), 5, 10, session.record);
    const auto sent = acked->get();
    EXPECT_EQ(s.offered, 50u);
    EXPECT_EQ(s.offered, s.sent + s.lost + s.decimated);
    EXPECT_GT(s.decimated, 0u);
    EXPECT_GE(s.sent, 10u);
    // One send at 0, one per 100 ms, one more before stop() and the final one at stop.
    EXPECT_LE(s.sent, static_cast<std::uint64_t>(session.seconds * 10) + 3) << "rate rule exceeded";
    for (const auto seq : sent)
        EXPECT_TRUE(std::find(received.begin(), received.end(), seq) != received.end())
            << "frame " << seq << " acknowledged but not received";
    ASSERT_FALSE(received.empty());
    EXPECT_EQ(received.back(), 49u) << "the latest frame must be sent at the end";
}

// ---- faults ----

TEST(DownstreamPeers, PeerAbsentAtStartCostsOnlyTheEarlyPackets) {
    TempDir dir;
    const int port = free_loopback_port();
    auto acked = std::make_shared<Acknowledged>();
    ds::SenderThread sender(std::make_unique<RecordingTransport>(tcp_client(port, 1, 0), acked),
                            fast_backoff());
    Peer peer;
    const Session session =
        run_session(60, {&sender}, {{20, [&] { peer = start_libmodbus_peer(dir, "late.log", port); }}});
    sender.stop();
    const auto s = sender.stats();
    print_stats(sender.name(), s, session);

    EXPECT_EQ(session.record.size(), 60u);  // the recording has every frame
    EXPECT_EQ(s.offered, 60u);
    EXPECT_EQ(s.offered, s.sent + s.lost);
    EXPECT_GE(s.connect_failures, 1u);
    EXPECT_GT(s.lost, 0u);
    EXPECT_GT(s.sent, 20u);
    const auto received = check_writes(read_log(dir.file("late.log")), 1, 0, session.record);
    EXPECT_EQ(received, acked->get());
    ASSERT_FALSE(received.empty());
    EXPECT_EQ(received.back(), 59u);
}

TEST(DownstreamPeers, PeerKilledMidSessionAndRestarted) {
    TempDir dir;
    Peer first = start_libmodbus_peer(dir, "first.log");
    ASSERT_GT(first.port, 0);
    const int port = first.port;
    auto acked = std::make_shared<Acknowledged>();
    ds::SenderThread sender(std::make_unique<RecordingTransport>(tcp_client(port, 1, 0, 300ms), acked),
                            fast_backoff());
    Peer second;
    const Session session =
        run_session(75, {&sender},
                    {{25, [&] { first.process->signal(SIGKILL); }},
                     {40, [&] { second = start_libmodbus_peer(dir, "second.log", port); }}});
    sender.stop();
    const auto s = sender.stats();
    print_stats(sender.name(), s, session);

    EXPECT_EQ(session.record.size(), 75u);
    EXPECT_EQ(s.offered, 75u);
    EXPECT_EQ(s.offered, s.sent + s.lost);
    EXPECT_GT(s.lost, 0u);
    EXPECT_GE(s.connects, 2u);
    const auto before = check_writes(read_log(dir.file("first.log")), 1, 0, session.record);
    const auto after = check_writes(read_log(dir.file("second.log")), 1, 0, session.record);
    ASSERT_FALSE(before.empty());
    ASSERT_FALSE(after.empty());
    EXPECT_LT(before.back(), after.front());
    EXPECT_LE(before.back(), 30u) << "the first server was killed at frame 25 (200 ms of scheduling slack)";
    // Frames queued while the link was down (at most queue_capacity = 8) go out first after the restart.
    EXPECT_GE(after.front(), 40u - 8u - 1u) << "the second server started at frame 40";
    EXPECT_EQ(after.back(), 74u);
    // Every acknowledged frame reached a server; the counters say the rest was lost.
    std::vector<std::uint64_t> received = before;
    received.insert(received.end(), after.begin(), after.end());
    for (const auto seq : acked->get())
        EXPECT_TRUE(std::find(received.begin(), received.end(), seq) != received.end()) << "frame " << seq;
    EXPECT_EQ(s.sent, acked->get().size());
    EXPECT_GE(received.size(), s.sent);
}

TEST(DownstreamPeers, SlowPeerCostsItsOwnPacketsOnlyAndNeverDelaysTheProducer) {
    TempDir dir;
    Peer slow = start_pymodbus_tcp(dir, "slow.log", 1, 250);  // sleeps 250 ms per request
    ASSERT_GT(slow.port, 0);
    Peer listener = start_peer({kPython, kDocDecoder, "udp", "--count", "50", "--lifetime", "20"},
                               dir.file("udp.stderr"));
    ASSERT_GT(listener.port, 0);
    auto acked = std::make_shared<Acknowledged>();
    ds::SenderThread modbus(std::make_unique<RecordingTransport>(tcp_client(slow.port, 1, 0, 1000ms), acked),
                            fast_backoff());
    ds::SenderThread udp(std::make_unique<ds::UdpSender>(ds::UdpConfig{"127.0.0.1", listener.port}));
    const Session session = run_session(50, {&modbus, &udp});
    modbus.stop();
    udp.stop();
    const auto s = modbus.stats();
    print_stats(modbus.name(), s, session);

    EXPECT_EQ(session.record.size(), 50u);
    EXPECT_EQ(s.offered, s.sent + s.lost);
    EXPECT_GT(s.lost, 0u);
    EXPECT_GE(s.sent, 3u);
    // A blocking hand-off would have taken a 250 ms server answer; the bound leaves scheduling noise room.
    EXPECT_LT(session.longest_offer, 100ms);
    EXPECT_EQ(check_writes(read_log(dir.file("slow.log")), 1, 0, session.record), acked->get());
    // The other transport lost nothing meanwhile.
    for (int i = 0; i < 50; ++i) {
        const auto line = listener.process->read_line(10s);
        ASSERT_TRUE(line);
        EXPECT_EQ(*line, canonical(session.record[static_cast<std::size_t>(i)]));
    }
    EXPECT_EQ(udp.stats().sent, 50u);
}

// ---- mbpoll against the unit's status/control server ----

namespace {
class CountingHandler final : public ds::ControlHandler {
  public:
    bool on_start() override { return add("start"); }
    bool on_stop() override { return add("stop"); }
    bool on_metadata(const std::string&, const std::string&, const std::string&) override {
        return add("metadata");
    }
    bool on_select_model(int i) override { return add("select " + std::to_string(i)); }
    std::vector<std::string> events() {
        std::lock_guard lock(mu_);
        return events_;
    }

  private:
    bool add(const std::string& e) {
        std::lock_guard lock(mu_);
        events_.push_back(e);
        return true;
    }
    std::mutex mu_;
    std::vector<std::string> events_;
};

// mbpoll prints one "[ref]: \tvalue" line per value.
std::vector<std::string> mbpoll_values(const std::string& output) {
    std::vector<std::string> values;
    std::istringstream lines(output);
    std::string line;
    while (std::getline(lines, line))
        if (!line.empty() && line[0] == '[')
            if (const auto colon = line.find("]:"); colon != std::string::npos) {
                std::string v = line.substr(colon + 2);
                v.erase(0, v.find_first_not_of(" \t"));
                values.push_back(v);
            }
    return values;
}

facecap::test::CommandResult mbpoll(int port, const std::vector<std::string>& args) {
    std::vector<std::string> argv = {"mbpoll", "-m", "tcp", "-p", std::to_string(port), "-a", "1",
                                     "-0",     "-1", "-o",  "2"};
    argv.insert(argv.end(), args.begin(), args.end());
    return facecap::test::run_command(argv, 20s);
}
}  // namespace

TEST(DownstreamPeers, MbpollReadsStatusAndStartsAndStopsASession) {
    CountingHandler handler;
    ds::ControlServerConfig config;
    config.port = 0;
    config.unit_id = 3;
    config.allow_list = {"127.0.0.1"};
    ds::ControlServer server(config, handler);
    server.set_models({"neutral.fcm", "actor_b.fcm"});
    ds::StatusSnapshot status;
    status.running = true;
    status.frame_state = ds::FrameState::Tracking;
    status.session_id = 17;
    status.frames_tracked = 1234;
    status.frames_dropped = 2;
    status.fps = 25.0f;
    status.latency_p50_ms = 6.5f;
    status.latency_p99_ms = 12.25f;
    server.update_status(status);

    const auto ints = mbpoll(server.port(), {"-t", "3", "-r", "0", "-c", "22", "127.0.0.1"});
    ASSERT_EQ(ints.exit_code, 0) << ints.output;
    const auto v = mbpoll_values(ints.output);
    ASSERT_EQ(v.size(), 22u) << ints.output;
    EXPECT_EQ(v[0], "1");
    EXPECT_EQ(v[1], "3");
    EXPECT_EQ(v[2], "1");
    EXPECT_EQ(v[3], "0");
    EXPECT_EQ(v[5], "17");
    EXPECT_EQ(v[7], "1234");
    EXPECT_EQ(v[9], "2");
    EXPECT_EQ(v[20], "2");

    const auto floats = mbpoll(server.port(), {"-t", "3:float", "-B", "-r", "10", "-c", "3", "127.0.0.1"});
    ASSERT_EQ(floats.exit_code, 0) << floats.output;
    const auto f = mbpoll_values(floats.output);
    ASSERT_EQ(f.size(), 3u) << floats.output;
    EXPECT_DOUBLE_EQ(std::stod(f[0]), 25.0);
    EXPECT_DOUBLE_EQ(std::stod(f[1]), 6.5);
    EXPECT_DOUBLE_EQ(std::stod(f[2]), 12.25);

    const auto start = mbpoll(server.port(), {"-t", "4", "-r", "0", "127.0.0.1", "1"});
    EXPECT_EQ(start.exit_code, 0) << start.output;
    const auto read_back = mbpoll(server.port(), {"-t", "4", "-r", "0", "-c", "2", "127.0.0.1"});
    const auto holding = mbpoll_values(read_back.output);
    ASSERT_EQ(holding.size(), 2u) << read_back.output;
    EXPECT_EQ(holding[0], "1");
    EXPECT_EQ(holding[1].rfind("65535", 0), 0u) << holding[1];  // mbpoll adds " (-1)"

    const auto stop = mbpoll(server.port(), {"-t", "4", "-r", "0", "127.0.0.1", "2"});
    EXPECT_EQ(stop.exit_code, 0) << stop.output;

    const auto refused = mbpoll(server.port(), {"-t", "4", "-r", "5", "127.0.0.1", "1"});
    EXPECT_NE(refused.exit_code, 0) << refused.output;
    EXPECT_NE(refused.output.find("Illegal data address"), std::string::npos) << refused.output;
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"start", "stop"}));
}

TEST(DownstreamPeers, MbpollIsRefusedWhenNotOnTheAllowList) {
    CountingHandler handler;
    ds::ControlServerConfig config;
    config.port = 0;
    config.allow_list = {"127.0.0.2"};
    ds::ControlServer server(config, handler);
    const auto start = mbpoll(server.port(), {"-t", "4", "-r", "0", "127.0.0.1", "1"});
    EXPECT_NE(start.exit_code, 0) << start.output;
    const auto read = mbpoll(server.port(), {"-t", "3", "-r", "0", "-c", "4", "127.0.0.1"});
    EXPECT_TRUE(mbpoll_values(read.output).empty()) << read.output;
    EXPECT_TRUE(handler.events().empty());
    EXPECT_GE(server.stats().refused, 2u);
}
