// Tests of ControlServer through a real Modbus client (libmodbus) and raw sockets on loopback: status
// registers, control writes, exceptions, allow-list, malformed and hostile clients.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <mutex>
#include <random>
#include <thread>

#include "facecap/downstream/control_server.hpp"

namespace ds = facecap::downstream;
using namespace std::chrono_literals;

namespace {

class RecordingHandler final : public ds::ControlHandler {
  public:
    bool on_start() override { return record("start", accept_start); }
    bool on_stop() override { return record("stop", true); }
    bool on_metadata(const std::string& scene, const std::string& take, const std::string& actor) override {
        return record("metadata " + scene + "|" + take + "|" + actor, true);
    }
    bool on_select_model(int index) override { return record("select " + std::to_string(index), true); }
    bool on_start_training() override { return record("training", accept_start); }

    std::vector<std::string> events() const {
        std::lock_guard lock(mu_);
        return events_;
    }
    std::atomic<bool> accept_start{true};

  private:
    bool record(const std::string& event, bool result) {
        std::lock_guard lock(mu_);
        events_.push_back(event);
        return result;
    }
    mutable std::mutex mu_;
    std::vector<std::string> events_;
};

// A libmodbus TCP client connected to the server under test.
struct Client {
    modbus_t* ctx;
    explicit Client(int port) : ctx(modbus_new_tcp("127.0.0.1", port)) {
        modbus_set_response_timeout(ctx, 2, 0);
        connected = modbus_connect(ctx) == 0;
    }
    ~Client() {
        modbus_close(ctx);
        modbus_free(ctx);
    }
    bool connected = false;
    std::vector<std::uint16_t> input(int address, int count) {
        std::vector<std::uint16_t> r(static_cast<std::size_t>(count));
        if (modbus_read_input_registers(ctx, address, count, r.data()) != count) r.clear();
        return r;
    }
    std::vector<std::uint16_t> holding(int address, int count) {
        std::vector<std::uint16_t> r(static_cast<std::size_t>(count));
        if (modbus_read_registers(ctx, address, count, r.data()) != count) r.clear();
        return r;
    }
    // 0 on success, else errno (EMBX... for a Modbus exception).
    int write(int address, std::vector<std::uint16_t> values) {
        const int n = static_cast<int>(values.size());
        const int rc = n == 1 ? modbus_write_register(ctx, address, values[0])
                              : modbus_write_registers(ctx, address, n, values.data());
        return rc == -1 ? errno : 0;
    }
};

std::vector<std::uint16_t> text_registers(const std::string& text, int count) {
    std::vector<std::uint16_t> r(static_cast<std::size_t>(count), 0);
    for (std::size_t i = 0; i < text.size() && i < 2 * r.size(); ++i)
        r[i / 2] =
            static_cast<std::uint16_t>(r[i / 2] | (static_cast<std::uint8_t>(text[i]) << (i % 2 ? 0 : 8)));
    return r;
}

std::string registers_text(const std::vector<std::uint16_t>& r) {
    std::string s;
    for (auto v : r)
        for (int shift : {8, 0})
            if (const char c = static_cast<char>((v >> shift) & 0xFF); c)
                s += c;
            else
                return s;
    return s;
}

ds::ControlServerConfig local_config() {
    ds::ControlServerConfig c;
    c.bind_address = "127.0.0.1";
    c.port = 0;
    c.unit_id = 3;
    return c;
}

// A raw TCP connection from a chosen loopback source address.
struct RawConnection {
    int fd = -1;
    RawConnection(int port, const char* source = "127.0.0.1") {
        fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in from{};
        from.sin_family = AF_INET;
        inet_pton(AF_INET, source, &from.sin_addr);
        ::bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_port = htons(static_cast<std::uint16_t>(port));
        inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
        connected = ::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) == 0;
    }
    ~RawConnection() { ::close(fd); }
    bool connected = false;
    void send(const std::vector<std::uint8_t>& bytes) {
        (void)::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    }
    // Bytes received within `timeout`; `closed` tells whether the server closed the connection.
    std::vector<std::uint8_t> receive(std::chrono::milliseconds timeout, bool* closed = nullptr) {
        std::vector<std::uint8_t> all;
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        if (closed) *closed = false;
        for (;;) {
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                deadline - std::chrono::steady_clock::now());
            pollfd p{fd, POLLIN, 0};
            if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) return all;
            std::uint8_t buffer[512];
            const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
            if (n <= 0) {
                if (closed) *closed = true;
                return all;
            }
            all.insert(all.end(), buffer, buffer + n);
            if (!closed && all.size() >= 8) return all;  // one answer is enough
        }
    }
};

// A Modbus TCP request frame: MBAP + unit 1 + PDU.
std::vector<std::uint8_t> frame(std::uint16_t transaction, const std::vector<std::uint8_t>& pdu) {
    const std::size_t length = pdu.size() + 1;  // unit id + PDU
    std::vector<std::uint8_t> f(7 + pdu.size());
    f[0] = static_cast<std::uint8_t>(transaction >> 8);
    f[1] = static_cast<std::uint8_t>(transaction);
    f[4] = static_cast<std::uint8_t>(length >> 8);
    f[5] = static_cast<std::uint8_t>(length);
    f[6] = 1;
    for (std::size_t i = 0; i < pdu.size(); ++i) f[7 + i] = pdu[i];
    return f;
}

}  // namespace

TEST(DownstreamControl, StatusRegistersShowTheSnapshot) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    ASSERT_GT(server.port(), 0);
    ds::StatusSnapshot s;
    s.running = true;
    s.frame_state = ds::FrameState::Recovering;
    s.session_id = 0x00012345;
    s.frames_tracked = 123456;
    s.frames_dropped = 5'000'000'000ULL;  // saturates
    s.fps = 59.94f;
    s.latency_p50_ms = 4.25f;
    s.latency_p99_ms = 11.5f;
    s.last_residual = 0.0123f;
    s.free_disk_bytes = 7ULL * 1024 * 1024 * 1024 + 5;  // 7168 MiB
    s.active_model = 1;
    server.update_status(s);
    server.set_models({"neutral.fcm", "actor_b.fcm"});

    Client client(server.port());
    ASSERT_TRUE(client.connected);
    const auto r = client.input(0, 22);
    ASSERT_EQ(r.size(), 22u) << modbus_strerror(errno);
    EXPECT_EQ(r[0], 1);  // map version
    EXPECT_EQ(r[1], 3);  // unit id
    EXPECT_EQ(r[2], 1);
    EXPECT_EQ(r[3], 2);
    EXPECT_EQ((r[4] << 16) | r[5], 0x00012345);
    EXPECT_EQ((static_cast<std::uint32_t>(r[6]) << 16) | r[7], 123456u);
    EXPECT_EQ((static_cast<std::uint32_t>(r[8]) << 16) | r[9], 0xFFFFFFFFu);
    EXPECT_EQ(modbus_get_float_abcd(&r[10]), 59.94f);
    EXPECT_EQ(modbus_get_float_abcd(&r[12]), 4.25f);
    EXPECT_EQ(modbus_get_float_abcd(&r[14]), 11.5f);
    EXPECT_EQ(modbus_get_float_abcd(&r[16]), 0.0123f);
    EXPECT_EQ((static_cast<std::uint32_t>(r[18]) << 16) | r[19], 7168u);
    EXPECT_EQ(r[20], 2);
    EXPECT_EQ(r[21], 1);

    s.running = false;
    s.active_model = -1;
    server.update_status(s);
    const auto again = client.input(0, 22);
    ASSERT_EQ(again.size(), 22u);
    EXPECT_EQ(again[2], 0);
    EXPECT_EQ(again[21], 0xFFFF);
}

TEST(DownstreamControl, ModelNamesAreReadable) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    const std::string long_name(40, 'x');
    server.set_models({"neutral.fcm", "actor_b.fcm", long_name});
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.input(20, 1), (std::vector<std::uint16_t>{3}));
    EXPECT_EQ(registers_text(client.input(32, 16)), "neutral.fcm");
    EXPECT_EQ(registers_text(client.input(48, 16)), "actor_b.fcm");
    EXPECT_EQ(registers_text(client.input(64, 16)), std::string(32, 'x'));
    EXPECT_EQ(registers_text(client.input(80, 16)), "");
    EXPECT_EQ(client.input(272, 16).size(), 16u);  // the last name slot exists
    EXPECT_THROW(server.set_models(std::vector<std::string>(17, "m")), std::invalid_argument);
}

TEST(DownstreamControl, StartAndStopThroughTheCommandRegister) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.holding(0, 2), (std::vector<std::uint16_t>{0, 0xFFFF}));
    EXPECT_EQ(client.write(0, {1}), 0);
    EXPECT_EQ(client.holding(0, 1), (std::vector<std::uint16_t>{1}));
    EXPECT_EQ(client.write(0, {2}), 0);
    EXPECT_EQ(client.holding(0, 1), (std::vector<std::uint16_t>{2}));
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"start", "stop"}));
}

TEST(DownstreamControl, CommandThreeStartsATrainingTakeAndTakeKindIsShown) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.write(0, {3}), 0);
    EXPECT_EQ(client.holding(0, 1), (std::vector<std::uint16_t>{3}));
    EXPECT_EQ(client.write(0, {4}), EMBXILVAL);  // still no command 4
    handler.accept_start = false;
    EXPECT_EQ(client.write(0, {3}), EMBXSFAIL);  // refused by the daemon: exception 04
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"training", "training"}));
    EXPECT_EQ(client.input(22, 1), (std::vector<std::uint16_t>{0}));
    ds::StatusSnapshot s;
    s.running = true;
    s.take_kind = 1;
    server.update_status(s);
    EXPECT_EQ(client.input(22, 1), (std::vector<std::uint16_t>{1}));
}

// The board's default list (loopback, RFC 1918 private ranges, link-local) as the server applies it.
TEST(DownstreamControl, DefaultAllowListAdmitsPrivateNetworksOnly) {
    const ds::AllowList list({"127.0.0.0/8", "10.0.0.0/8", "172.16.0.0/12", "192.168.0.0/16", "169.254.0.0/16"});
    auto ip = [](const char* text) {
        in_addr a{};
        EXPECT_EQ(inet_pton(AF_INET, text, &a), 1) << text;
        return ntohl(a.s_addr);
    };
    for (const char* in : {"127.0.0.1", "127.255.255.254", "10.0.0.1", "10.255.255.255", "172.16.0.1",
                           "172.31.255.255", "192.168.0.1", "192.168.255.255", "169.254.0.1", "169.254.255.254"})
        EXPECT_TRUE(list.admits(ip(in))) << in;
    for (const char* out : {"8.8.8.8", "9.255.255.255", "11.0.0.0", "172.15.255.255", "172.32.0.0", "192.167.255.255",
                            "192.169.0.0", "169.253.255.255", "169.255.0.0", "100.64.0.1", "0.0.0.0", "255.255.255.255"})
        EXPECT_FALSE(list.admits(ip(out))) << out;
    EXPECT_FALSE(list.admits_everyone());
    EXPECT_TRUE(ds::AllowList(std::vector<std::string>{}).admits_everyone());
    EXPECT_TRUE(ds::AllowList(std::vector<std::string>{}).admits(ip("8.8.8.8")));
    EXPECT_TRUE(ds::AllowList({"10.0.0.0/8", "0.0.0.0/0"}).admits_everyone());
    EXPECT_FALSE(ds::AllowList({"0.0.0.0/1"}).admits_everyone());
    EXPECT_FALSE(ds::AllowList({"0.0.0.0/1"}).admits(ip("128.0.0.1")));
}

TEST(DownstreamControl, AllowListTakesNetworks) {
    RecordingHandler handler;
    auto config = local_config();
    config.allow_list = {"10.1.2.3", "127.0.0.0/30"};  // 127.0.0.0 .. 127.0.0.3
    ds::ControlServer server(config, handler);
    for (const char* from : {"127.0.0.1", "127.0.0.3"}) {
        RawConnection c(server.port(), from);
        ASSERT_TRUE(c.connected);
        c.send(frame(7, {0x03, 0x00, 0x00, 0x00, 0x01}));  // read COMMAND
        EXPECT_EQ(c.receive(2s).size(), 11u) << from;   // MBAP 7 + FC + count + 2 bytes
    }
    RawConnection outside(server.port(), "127.0.0.4");
    ASSERT_TRUE(outside.connected);
    outside.send(frame(8, {0x03, 0x00, 0x00, 0x00, 0x01}));
    bool closed = false;
    EXPECT_TRUE(outside.receive(2s, &closed).empty());
    EXPECT_TRUE(closed);

    auto everyone = local_config();
    everyone.allow_list = {"0.0.0.0/0"};
    ds::ControlServer open_server(everyone, handler);
    RawConnection any(open_server.port(), "127.0.0.9");
    any.send(frame(9, {0x03, 0x00, 0x00, 0x00, 0x01}));
    EXPECT_EQ(any.receive(2s).size(), 11u);

    for (const char* bad : {"10.0.0.0/33", "10.0.0.0/", "10.0.0.0/x", "10.0.0/8", "10.0.0.0/-1"}) {
        auto c = local_config();
        c.allow_list = {bad};
        try {
            ds::ControlServer s(c, handler);
            ADD_FAILURE() << "accepted " << bad;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
        }
    }
}

TEST(DownstreamControl, ModelSelectionRunsBeforeTheCommandInOneRequest) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    server.set_models({"a.fcm", "b.fcm", "c.fcm"});
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.write(0, {1, 2}), 0);
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"select 2", "start"}));
    EXPECT_EQ(client.holding(0, 2), (std::vector<std::uint16_t>{1, 2}));
}

TEST(DownstreamControl, TakeMetadataIsDeliveredAsOneSlate) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    std::vector<std::uint16_t> slate = text_registers("Scene 12", 16);
    for (auto v : text_registers("Take 3A", 16)) slate.push_back(v);
    for (auto v : text_registers("Ada Lovelace", 16)) slate.push_back(v);
    EXPECT_EQ(client.write(16, slate), 0);
    EXPECT_EQ(registers_text(client.holding(32, 16)), "Take 3A");
    // Rewriting the take only keeps scene and actor.
    EXPECT_EQ(client.write(32, text_registers("Take 4", 16)), 0);
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"metadata Scene 12|Take 3A|Ada Lovelace",
                                                          "metadata Scene 12|Take 4|Ada Lovelace"}));
}

TEST(DownstreamControl, WritesOutsideTheControlRegistersAreRefused) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    server.set_models({"a.fcm"});
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.write(5, {1}), EMBXILADD);  // reserved
    EXPECT_EQ(client.write(2, {1}), EMBXILADD);
    EXPECT_EQ(client.write(15, {1, 0}), EMBXILADD);                            // starts in the gap
    EXPECT_EQ(client.write(0, std::vector<std::uint16_t>(20, 1)), EMBXILADD);  // runs over the gap
    EXPECT_EQ(client.write(64, {1}), EMBXILADD);                               // past the map
    EXPECT_EQ(client.write(60, std::vector<std::uint16_t>(8, 0x4141)), EMBXILADD);
    EXPECT_EQ(client.write(1000, {1}), EMBXILADD);
    EXPECT_EQ(client.write(0, {7}), EMBXILVAL);  // not a command
    EXPECT_EQ(client.write(1, {1}), EMBXILVAL);  // only model 0 exists
    EXPECT_TRUE(handler.events().empty());
    EXPECT_EQ(client.holding(0, 2), (std::vector<std::uint16_t>{0, 0xFFFF}));
    EXPECT_EQ(client.holding(60, 4), (std::vector<std::uint16_t>(4, 0)));
    EXPECT_GE(server.stats().exceptions, 9u);
}

TEST(DownstreamControl, RefusedActionAnswersException4) {
    RecordingHandler handler;
    handler.accept_start = false;
    ds::ControlServer server(local_config(), handler);
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.write(0, {1}), EMBXSFAIL);
    EXPECT_EQ(client.holding(0, 1), (std::vector<std::uint16_t>{0}));
}

TEST(DownstreamControl, ReadsBeyondTheMapsAndOtherFunctionsAreRefused) {
    RecordingHandler handler;
    ds::ControlServer server(local_config(), handler);
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    std::uint16_t r[125];
    EXPECT_EQ(modbus_read_input_registers(client.ctx, 280, 10, r), -1);
    EXPECT_EQ(errno, EMBXILADD);
    EXPECT_EQ(modbus_read_registers(client.ctx, 60, 5, r), -1);
    EXPECT_EQ(errno, EMBXILADD);
    std::uint8_t bits[8];
    EXPECT_EQ(modbus_read_bits(client.ctx, 0, 8, bits), -1);  // coils: not offered
    EXPECT_EQ(errno, EMBXILFUN);
    EXPECT_EQ(modbus_write_bit(client.ctx, 0, 1), -1);
    EXPECT_EQ(errno, EMBXILFUN);
    EXPECT_EQ(modbus_mask_write_register(client.ctx, 0, 0, 1), -1);
    EXPECT_EQ(errno, EMBXILFUN);
    EXPECT_EQ(client.input(0, 125).size(), 125u);  // the largest legal read
    EXPECT_TRUE(handler.events().empty());
}

TEST(DownstreamControl, ClientsNotOnTheAllowListAreDisconnected) {
    RecordingHandler handler;
    auto config = local_config();
    config.allow_list = {"127.0.0.2"};
    ds::ControlServer server(config, handler);

    // From 127.0.0.1: the kernel completes the handshake, the server closes at accept.
    {
        Client client(server.port());
        EXPECT_NE(client.write(0, {1}), 0);
        EXPECT_TRUE(client.holding(0, 1).empty());
    }
    RawConnection refused(server.port(), "127.0.0.1");
    ASSERT_TRUE(refused.connected);
    refused.send(frame(1, {0x06, 0x00, 0x00, 0x00, 0x01}));  // write COMMAND = start
    bool closed = false;
    EXPECT_TRUE(refused.receive(2s, &closed).empty());
    EXPECT_TRUE(closed);
    EXPECT_TRUE(handler.events().empty());
    EXPECT_GE(server.stats().refused, 2u);

    // From 127.0.0.2 the same request is served.
    RawConnection allowed(server.port(), "127.0.0.2");
    ASSERT_TRUE(allowed.connected);
    allowed.send(frame(2, {0x06, 0x00, 0x00, 0x00, 0x01}));
    const auto answer = allowed.receive(2s);
    EXPECT_EQ(answer, frame(2, {0x06, 0x00, 0x00, 0x00, 0x01}));  // FC06 echoes the request
    EXPECT_EQ(handler.events(), (std::vector<std::string>{"start"}));
}

TEST(DownstreamControl, MalformedRequestsNeitherCrashNorAct) {
    RecordingHandler handler;
    auto config = local_config();
    config.frame_timeout = 200ms;
    ds::ControlServer server(config, handler);
    ds::StatusSnapshot status;
    status.session_id = 99;
    server.update_status(status);

    // The app keeps publishing status while hostile clients talk to the server.
    std::atomic<bool> publishing{true};
    std::atomic<long> published{0};
    std::thread app([&] {
        ds::StatusSnapshot s = status;
        while (publishing) {
            server.update_status(s);
            ++published;
            std::this_thread::sleep_for(100us);
        }
    });

    auto expect_closed = [&](const std::vector<std::uint8_t>& bytes, const char* what) {
        RawConnection c(server.port());
        ASSERT_TRUE(c.connected) << what;
        c.send(bytes);
        bool closed = false;
        c.receive(3s, &closed);
        EXPECT_TRUE(closed) << what << ": the server should drop the connection";
    };
    expect_closed(
        {'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P', '/', '1', '.', '1', '\r', '\n', '\r', '\n'},
        "HTTP");
    expect_closed({0, 1, 0, 1, 0, 6, 1, 3, 0, 0, 0, 1}, "protocol id 1");
    expect_closed({0, 1, 0, 0, 0, 0, 1}, "length 0");
    expect_closed({0, 1, 0, 0, 0xFF, 0xFF, 1, 3}, "length 65535");
    expect_closed({0, 1, 0, 0, 0, 6, 1, 3, 0}, "truncated, then silence");  // closed after frame_timeout
    std::mt19937 rng(5);
    std::vector<std::uint8_t> junk(10000);
    for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
    expect_closed(junk, "random bytes");

    // Well framed but inconsistent requests get exception 03 and change nothing.
    auto expect_exception = [&](const std::vector<std::uint8_t>& pdu, std::uint8_t code, const char* what) {
        RawConnection c(server.port());
        ASSERT_TRUE(c.connected) << what;
        c.send(frame(9, pdu));
        const auto answer = c.receive(2s);
        ASSERT_EQ(answer.size(), 9u) << what;
        EXPECT_EQ(answer[7], pdu[0] | 0x80) << what;
        EXPECT_EQ(answer[8], code) << what;
    };
    expect_exception({0x10, 0, 0, 0, 1, 4, 0, 1}, 0x03, "FC16 byte count 4 for 1 register");
    expect_exception({0x10, 0, 0, 0, 2, 4, 0, 1}, 0x03, "FC16 data shorter than its byte count");
    expect_exception({0x10, 0, 0, 0, 0, 0}, 0x03, "FC16 of 0 registers");
    expect_exception({0x03, 0, 0, 0, 0}, 0x03, "read of 0 registers");
    expect_exception({0x04, 0, 0, 0, 126}, 0x03, "read of 126 registers");
    expect_exception({0x06, 0, 0, 0}, 0x03, "short FC06");
    expect_exception({0x2B, 0x0E, 1, 0}, 0x01, "device identification");
    expect_exception({0x00}, 0x01, "function 0");

    // Two requests in one segment are both answered.
    {
        RawConnection c(server.port());
        auto two = frame(1, {0x04, 0, 4, 0, 2});
        const auto second = frame(2, {0x04, 0, 0, 0, 1});
        two.insert(two.end(), second.begin(), second.end());
        c.send(two);
        std::vector<std::uint8_t> answers;
        for (int i = 0; i < 20 && answers.size() < 13 + 11; ++i) {
            const auto part = c.receive(500ms);
            answers.insert(answers.end(), part.begin(), part.end());
        }
        ASSERT_EQ(answers.size(), 13u + 11u);
        EXPECT_EQ(answers[12], 99);     // session id low word
        EXPECT_EQ(answers[13 + 1], 2);  // second transaction id
    }

    publishing = false;
    app.join();
    EXPECT_GT(published.load(), 0);
    EXPECT_TRUE(handler.events().empty());
    Client client(server.port());
    ASSERT_TRUE(client.connected);
    EXPECT_EQ(client.input(4, 2), (std::vector<std::uint16_t>{0, 99}));  // still serving, status intact
    EXPECT_GE(server.stats().malformed, 6u);
}

TEST(DownstreamControl, TooManyClientsAndIdleClientsAreClosed) {
    RecordingHandler handler;
    auto config = local_config();
    config.max_clients = 2;
    config.idle_timeout = 300ms;
    ds::ControlServer server(config, handler);
    RawConnection a(server.port()), b(server.port());
    ASSERT_TRUE(a.connected && b.connected);
    std::this_thread::sleep_for(50ms);  // both accepted
    RawConnection c(server.port());
    bool closed = false;
    c.receive(2s, &closed);
    EXPECT_TRUE(closed) << "a third client over max_clients=2 must be closed";
    a.receive(3s, &closed);
    EXPECT_TRUE(closed) << "an idle client must be closed after idle_timeout";
    EXPECT_GE(server.stats().refused, 1u);
}

// Issue 22 defect 7: idle connections filling every slot do not lock other clients out for idle_timeout;
// repeating the attack does not either.
TEST(DownstreamControl, IdleConnectionsCannotLockOtherClientsOut) {
    RecordingHandler handler;
    auto config = local_config();
    config.max_clients = 4;
    config.frame_timeout = 200ms;
    config.idle_timeout = 60s;
    ds::ControlServer server(config, handler);
    for (int round = 0; round < 3; ++round) {
        SCOPED_TRACE("round " + std::to_string(round));
        std::vector<std::unique_ptr<RawConnection>> idle;
        for (int i = 0; i < 4; ++i) {
            idle.push_back(std::make_unique<RawConnection>(server.port()));
            ASSERT_TRUE(idle.back()->connected);
        }
        std::this_thread::sleep_for(300ms);  // all four accepted, silent longer than frame_timeout
        Client client(server.port());
        ASSERT_TRUE(client.connected);
        const auto r = client.input(ds::status_reg::kMapVersion, 2);
        ASSERT_EQ(r.size(), 2u) << "a client was locked out by idle connections";
        EXPECT_EQ(r[0], ds::status_reg::kMapVersionValue);
        // A client that keeps asking is not the one evicted by the next newcomer.
        std::this_thread::sleep_for(250ms);
        EXPECT_EQ(client.input(ds::status_reg::kUnitId, 1).size(), 1u);
        Client second(server.port());
        EXPECT_EQ(second.input(ds::status_reg::kUnitId, 1).size(), 1u);
        EXPECT_EQ(client.input(ds::status_reg::kUnitId, 1).size(), 1u) << "the active client was evicted";
    }
    EXPECT_GE(server.stats().evicted, 6u);
}

TEST(DownstreamControl, ConfigurationErrorsNameTheProblem) {
    RecordingHandler handler;
    auto bad_list = local_config();
    bad_list.allow_list = {"127.0.0.1", "studio-pc"};
    try {
        ds::ControlServer server(bad_list, handler);
        FAIL() << "accepted a host name in the allow-list";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'studio-pc'"), std::string::npos) << e.what();
    }
    auto bad_bind = local_config();
    bad_bind.bind_address = "127.0.0";
    EXPECT_THROW(ds::ControlServer(bad_bind, handler), std::invalid_argument);

    ds::ControlServer first(local_config(), handler);
    auto same_port = local_config();
    same_port.port = first.port();
    try {
        ds::ControlServer second(same_port, handler);
        FAIL() << "listened twice on one port";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(first.port())), std::string::npos)
            << e.what();
    }
    first.stop();
    first.stop();  // idempotent
}
