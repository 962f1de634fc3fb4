// Tests of SenderThread with scripted transports (order, drop-oldest, never blocking, decimation, backoff)
// and of UdpSender over loopback.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <condition_variable>
#include <future>
#include <mutex>

#include "downstream_test_util.hpp"
#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "facecap/downstream/udp_sender.hpp"

namespace ds = facecap::downstream;
using facecap::test::make_packet;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

// What a scripted transport saw; shared with the test because the SenderThread owns the transport.
struct Script {
    std::mutex mu;
    std::condition_variable cv;
    int allowed_sends = 1 << 30;  // send() number n (from 1) waits until n <= allowed_sends
    int sends_entered = 0;        // send() calls begun
    int connect_failures_left = 0;
    int send_failures_left = 0;  // next sends fail and drop the link
    std::vector<std::uint64_t> delivered;
    std::vector<Clock::time_point> connect_attempts;

    void allow(int n) {
        {
            std::lock_guard lock(mu);
            allowed_sends = n;
        }
        cv.notify_all();
    }
    void open_gate() { allow(1 << 30); }
    bool wait_sends_entered(int n, std::chrono::milliseconds timeout) {
        std::unique_lock lock(mu);
        return cv.wait_for(lock, timeout, [&] { return sends_entered >= n; });
    }
};

class ScriptedTransport final : public ds::Transport {
  public:
    explicit ScriptedTransport(std::shared_ptr<Script> script) : script_(std::move(script)) {}
    std::string name() const override { return "scripted"; }
    bool connect() override {
        std::lock_guard lock(script_->mu);
        script_->connect_attempts.push_back(Clock::now());
        if (script_->connect_failures_left > 0) {
            --script_->connect_failures_left;
            return false;
        }
        up_ = true;
        return true;
    }
    void disconnect() override { up_ = false; }
    bool connected() const override { return up_; }
    bool send(const std::vector<std::uint8_t>& bytes) override {
        std::unique_lock lock(script_->mu);
        const int number = ++script_->sends_entered;
        script_->cv.notify_all();
        script_->cv.wait(lock, [&] { return number <= script_->allowed_sends; });
        if (script_->send_failures_left > 0) {
            --script_->send_failures_left;
            up_ = false;
            return false;
        }
        const auto packet = ds::decode(bytes);
        if (!packet) return false;
        script_->delivered.push_back(packet->frame_seq);
        return true;
    }
    std::string last_error() const override { return "scripted failure"; }

  private:
    std::shared_ptr<Script> script_;
    bool up_ = false;
};

std::vector<std::uint64_t> delivered(Script& script) {
    std::lock_guard lock(script.mu);
    return script.delivered;
}

void expect_counts_add_up(const ds::SenderStats& s) {
    EXPECT_EQ(s.offered, s.sent + s.lost + s.decimated) << "offered " << s.offered << " sent " << s.sent
                                                        << " lost " << s.lost << " decimated " << s.decimated;
}

}  // namespace

TEST(DownstreamSender, DeliversEveryPacketInOrderWhenThePeerKeepsUp) {
    auto script = std::make_shared<Script>();
    ds::SenderConfig config;
    config.queue_capacity = 256;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    for (std::uint64_t i = 0; i < 200; ++i) EXPECT_TRUE(sender.offer(make_packet(i)));
    sender.stop();
    std::vector<std::uint64_t> expected(200);
    for (std::uint64_t i = 0; i < 200; ++i) expected[i] = i;
    EXPECT_EQ(delivered(*script), expected);
    const auto s = sender.stats();
    EXPECT_EQ(s.sent, 200u);
    EXPECT_EQ(s.lost, 0u);
    EXPECT_EQ(s.connects, 1u);
    expect_counts_add_up(s);
}

TEST(DownstreamSender, OfferNeverBlocksWhileThePeerIsStuck) {
    auto script = std::make_shared<Script>();
    script->allowed_sends = 0;  // the transport hangs in send() until released
    ds::SenderConfig config;
    config.queue_capacity = 8;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    sender.offer(make_packet(0));
    ASSERT_TRUE(script->wait_sends_entered(1, 5s));

    constexpr std::uint64_t kOffers = 20000;
    auto producer = std::async(std::launch::async, [&] {
        for (std::uint64_t i = 1; i <= kOffers; ++i) sender.offer(make_packet(i));
    });
    // If offer() waited for the transport, this would never finish while the gate is shut.
    ASSERT_EQ(producer.wait_for(30s), std::future_status::ready) << "offer() blocked on a stuck transport";

    auto s = sender.stats();
    EXPECT_EQ(s.offered, kOffers + 1);
    EXPECT_EQ(s.queued, 8u);
    EXPECT_EQ(s.lost, kOffers - 8);  // everything but the newest 8 made room
    script->open_gate();
    sender.stop();
    s = sender.stats();
    expect_counts_add_up(s);
    std::vector<std::uint64_t> expected = {0};
    for (std::uint64_t i = kOffers - 7; i <= kOffers; ++i) expected.push_back(i);
    EXPECT_EQ(delivered(*script), expected);
}

TEST(DownstreamSender, FullQueueDropsTheOldest) {
    auto script = std::make_shared<Script>();
    script->allowed_sends = 0;
    ds::SenderConfig config;
    config.queue_capacity = 8;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    sender.offer(make_packet(0));
    ASSERT_TRUE(script->wait_sends_entered(1, 5s));
    for (std::uint64_t i = 1; i <= 9; ++i) EXPECT_TRUE(sender.offer(make_packet(i)));
    EXPECT_EQ(sender.stats().lost, 1u);
    script->open_gate();
    sender.stop();
    EXPECT_EQ(delivered(*script), (std::vector<std::uint64_t>{0, 2, 3, 4, 5, 6, 7, 8, 9}));
    expect_counts_add_up(sender.stats());
}

TEST(DownstreamSender, FullWaitMakesASlowPeerLosslessForAReplay) {
    // Replay mode: the producer outruns the peer; every packet still arrives, in order, none lost.
    auto script = std::make_shared<Script>();
    script->allowed_sends = 0;
    ds::SenderConfig config;
    config.queue_capacity = 4;
    config.full_wait = 30s;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    constexpr std::uint64_t kOffers = 200;
    auto producer = std::async(std::launch::async, [&] {
        for (std::uint64_t i = 0; i < kOffers; ++i) EXPECT_TRUE(sender.offer(make_packet(i)));
    });
    // Release the peer one send at a time while the producer waits on the full queue.
    for (int n = 1; n <= static_cast<int>(kOffers); ++n) {
        ASSERT_TRUE(script->wait_sends_entered(n, 10s)) << "send " << n;
        script->allow(n);
    }
    ASSERT_EQ(producer.wait_for(30s), std::future_status::ready);
    sender.stop();
    std::vector<std::uint64_t> expected(kOffers);
    for (std::uint64_t i = 0; i < kOffers; ++i) expected[i] = i;
    EXPECT_EQ(delivered(*script), expected);
    const auto s = sender.stats();
    EXPECT_EQ(s.lost, 0u);
    expect_counts_add_up(s);
}

TEST(DownstreamSender, FullWaitIsBoundedThenDropsTheOldest) {
    auto script = std::make_shared<Script>();
    script->allowed_sends = 0;  // stuck peer
    ds::SenderConfig config;
    config.queue_capacity = 4;
    config.full_wait = 50ms;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    sender.offer(make_packet(0));
    ASSERT_TRUE(script->wait_sends_entered(1, 5s));
    for (std::uint64_t i = 1; i <= 4; ++i) EXPECT_TRUE(sender.offer(make_packet(i)));
    EXPECT_EQ(sender.stats().lost, 0u);
    const auto started = Clock::now();
    EXPECT_TRUE(sender.offer(make_packet(5)));  // waits for room, none comes, drops packet 1
    EXPECT_GE(Clock::now() - started, 50ms);
    EXPECT_EQ(sender.stats().lost, 1u);
    script->open_gate();
    sender.stop();
    EXPECT_EQ(delivered(*script), (std::vector<std::uint64_t>{0, 2, 3, 4, 5}));
    expect_counts_add_up(sender.stats());
}

// Issue 22 defect 6: a dead peer (refuses every connect, or accepts and times out every send) is down, not
// slow: replay's full_wait does not apply to it, offers go on at the producer's speed and its packets are
// counted lost; when it answers again it gets the packets again.
TEST(DownstreamSender, ADeadPeerDoesNotStallAReplay) {
    for (const bool refuses : {true, false}) {
        SCOPED_TRACE(refuses ? "refuses connections" : "never answers");
        auto script = std::make_shared<Script>();
        if (refuses) script->connect_failures_left = 1 << 30;
        else script->send_failures_left = 1 << 30;
        ds::SenderConfig config;
        config.queue_capacity = 4;
        config.full_wait = 1s;  // as facecapd's replay and virtual-time pacing
        config.backoff_initial = 10ms;
        config.backoff_max = 200ms;
        ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
        constexpr std::uint64_t kOffers = 50;
        const auto started = Clock::now();
        for (std::uint64_t i = 0; i < kOffers; ++i) {
            EXPECT_TRUE(sender.offer(make_packet(i)));
            std::this_thread::sleep_for(2ms);  // a replay's frame time
        }
        const auto took = Clock::now() - started;
        // Waiting for the dead peer was ~1 s per frame once the queue was full (46 s here).
        EXPECT_LT(took, 10s) << std::chrono::duration_cast<std::chrono::milliseconds>(took).count() << " ms";
        EXPECT_TRUE(sender.stats().down);
        // Back alive: the next packets arrive.
        {
            std::lock_guard lock(script->mu);
            script->connect_failures_left = 0;
            script->send_failures_left = 0;
        }
        std::this_thread::sleep_for(300ms);  // one backoff
        for (std::uint64_t i = kOffers; i < kOffers + 3; ++i) EXPECT_TRUE(sender.offer(make_packet(i)));
        sender.stop();
        const auto s = sender.stats();
        const auto got = delivered(*script);
        EXPECT_EQ(s.sent, got.size());
        ASSERT_FALSE(got.empty());
        EXPECT_EQ(got.back(), kOffers + 2);
        EXPECT_FALSE(s.down);
        EXPECT_EQ(s.lost, kOffers + 3 - got.size());
        expect_counts_add_up(s);
    }
}

TEST(DownstreamSender, RateLimitSendsTheNewestAndCountsTheRestDecimated) {
    auto script = std::make_shared<Script>();
    script->allowed_sends = 0;
    ds::SenderConfig config;
    config.queue_capacity = 16;
    config.max_rate_hz = 20;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    sender.offer(make_packet(0));
    ASSERT_TRUE(script->wait_sends_entered(1, 5s));
    for (std::uint64_t i = 1; i <= 9; ++i) sender.offer(make_packet(i));
    script->allow(1);
    ASSERT_TRUE(script->wait_sends_entered(2, 5s));  // the next slot took the newest and waits in send
    for (std::uint64_t i = 10; i <= 12; ++i) sender.offer(make_packet(i));
    script->open_gate();
    sender.stop();  // the final frame goes out at once
    const auto sent = delivered(*script);
    ASSERT_EQ(sent.size(), 3u);
    EXPECT_EQ(sent[0], 0u);
    EXPECT_EQ(sent[1], 9u);
    EXPECT_EQ(sent[2], 12u);
    const auto s = sender.stats();
    EXPECT_EQ(s.decimated, 8u + 2u);
    EXPECT_EQ(s.lost, 0u);
    expect_counts_add_up(s);
}

TEST(DownstreamSender, RateLimitSpacesTheSends) {
    auto script = std::make_shared<Script>();
    ds::SenderConfig config;
    config.queue_capacity = 4;
    config.max_rate_hz = 25;  // 40 ms apart at least
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    const auto start = Clock::now();
    for (std::uint64_t i = 0; i < 40; ++i) {
        sender.offer(make_packet(i));
        std::this_thread::sleep_for(5ms);
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    sender.stop();
    const auto s = sender.stats();
    // Sends start at least 40 ms apart: one at 0, one per 40 ms, one more before stop() and the final one at
    // stop, an upper bound that slowness cannot break.
    EXPECT_LE(s.sent, static_cast<std::uint64_t>(seconds * 25) + 3);
    EXPECT_GE(s.sent, 2u);
    EXPECT_GT(s.decimated, 0u);
    expect_counts_add_up(s);
    EXPECT_EQ(delivered(*script).back(), 39u) << "the last frame must be sent";
}

TEST(DownstreamSender, BackoffDelayDoublesUpToTheCap) {
    using ms = std::chrono::milliseconds;
    EXPECT_EQ(ds::backoff_delay(1, ms(100), ms(5000)), ms(100));
    EXPECT_EQ(ds::backoff_delay(2, ms(100), ms(5000)), ms(200));
    EXPECT_EQ(ds::backoff_delay(3, ms(100), ms(5000)), ms(400));
    EXPECT_EQ(ds::backoff_delay(6, ms(100), ms(5000)), ms(3200));
    EXPECT_EQ(ds::backoff_delay(7, ms(100), ms(5000)), ms(5000));
    EXPECT_EQ(ds::backoff_delay(1000, ms(100), ms(5000)), ms(5000));
}

TEST(DownstreamSender, ReconnectsWithExponentialBackoff) {
    auto script = std::make_shared<Script>();
    script->connect_failures_left = 4;
    ds::SenderConfig config;
    config.backoff_initial = 20ms;
    config.backoff_max = 60ms;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    sender.offer(make_packet(1));
    ASSERT_TRUE(script->wait_sends_entered(1, 10s));
    sender.stop();
    const auto s = sender.stats();
    EXPECT_EQ(s.connect_failures, 4u);
    EXPECT_EQ(s.connects, 1u);
    EXPECT_EQ(s.sent, 1u);
    std::lock_guard lock(script->mu);
    ASSERT_EQ(script->connect_attempts.size(), 5u);
    const std::chrono::milliseconds expected[] = {20ms, 40ms, 60ms, 60ms};
    for (int i = 0; i < 4; ++i)
        EXPECT_GE(script->connect_attempts[i + 1] - script->connect_attempts[i], expected[i]) << "gap " << i;
}

TEST(DownstreamSender, BrokenLinkCostsThePacketAndIsReopened) {
    auto script = std::make_shared<Script>();
    script->send_failures_left = 1;
    ds::SenderConfig config;
    config.queue_capacity = 16;
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script), config);
    for (std::uint64_t i = 0; i < 5; ++i) sender.offer(make_packet(i));
    sender.stop();
    const auto s = sender.stats();
    EXPECT_EQ(s.lost, 1u);
    EXPECT_EQ(s.sent, 4u);
    EXPECT_EQ(s.connects, 2u);
    EXPECT_EQ(s.last_error, "scripted failure");
    EXPECT_EQ(delivered(*script), (std::vector<std::uint64_t>{1, 2, 3, 4}));
}

TEST(DownstreamSender, StopWithTheLinkDownCountsTheQueueLostAndReturns) {
    auto script = std::make_shared<Script>();
    script->connect_failures_left = 1000000;
    ds::SenderConfig config;
    config.backoff_initial = 5000ms;
    config.backoff_max = 5000ms;
    auto sender = std::make_unique<ds::SenderThread>(std::make_unique<ScriptedTransport>(script), config);
    for (std::uint64_t i = 0; i < 5; ++i) sender->offer(make_packet(i));
    // stop() must not sit out the 5 s backoff.
    auto stopping = std::async(std::launch::async, [&] { sender->stop(); });
    ASSERT_EQ(stopping.wait_for(3s), std::future_status::ready);
    const auto s = sender->stats();
    EXPECT_EQ(s.sent, 0u);
    EXPECT_EQ(s.lost, 5u);
    EXPECT_FALSE(s.connected);
    EXPECT_FALSE(sender->offer(make_packet(6)));  // after stop: refused and counted
    EXPECT_EQ(sender->stats().lost, 6u);
    expect_counts_add_up(sender->stats());
}

TEST(DownstreamSender, RefusesImagesOfTheWrongSize) {
    auto script = std::make_shared<Script>();
    ds::SenderThread sender(std::make_unique<ScriptedTransport>(script));
    const std::vector<std::uint8_t> short_image(100, 0);
    EXPECT_FALSE(sender.offer_encoded(short_image));
    EXPECT_TRUE(sender.offer_encoded(ds::encode(make_packet(3))));
    sender.stop();
    EXPECT_EQ(sender.stats().lost, 1u);
    EXPECT_EQ(sender.stats().sent, 1u);
}

TEST(DownstreamSender, RejectsBadConfiguration) {
    auto script = std::make_shared<Script>();
    ds::SenderConfig zero_queue;
    zero_queue.queue_capacity = 0;
    EXPECT_THROW(ds::SenderThread(std::make_unique<ScriptedTransport>(script), zero_queue),
                 std::invalid_argument);
    EXPECT_THROW(ds::SenderThread(nullptr), std::invalid_argument);
    ds::SenderConfig negative_wait;
    negative_wait.full_wait = std::chrono::milliseconds(-1);
    EXPECT_THROW(ds::SenderThread(std::make_unique<ScriptedTransport>(script), negative_wait),
                 std::invalid_argument);
}

TEST(DownstreamSender, StatsAsJson) {
    ds::SenderStats s;
    s.offered = 10;
    s.sent = 7;
    s.lost = 2;
    s.decimated = 1;
    s.connects = 1;
    EXPECT_EQ(ds::to_json("udp \"studio\"", s),
              "{\"name\":\"udp "
              "\\\"studio\\\"\",\"sent\":7,\"lost\":2,\"decimated\":1,\"offered\":10,\"connects\":1,"
              "\"connect_failures\":0}");
}

// ---- UDP over loopback ----

namespace {
struct UdpReceiver {
    int fd = -1;
    int port = 0;
    UdpReceiver() {
        fd = ::socket(AF_INET, SOCK_DGRAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
        socklen_t len = sizeof a;
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
        port = ntohs(a.sin_port);
    }
    ~UdpReceiver() { ::close(fd); }
    std::optional<std::vector<std::uint8_t>> receive(int timeout_ms) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, timeout_ms) <= 0) return std::nullopt;
        std::vector<std::uint8_t> buffer(2048);
        const ssize_t n = ::recv(fd, buffer.data(), buffer.size(), 0);
        if (n < 0) return std::nullopt;
        buffer.resize(static_cast<std::size_t>(n));
        return buffer;
    }
};
}  // namespace

TEST(DownstreamUdp, EveryDatagramIsOnePacketImage) {
    UdpReceiver receiver;
    ds::SenderConfig config;
    config.queue_capacity = 128;
    ds::SenderThread sender(std::make_unique<ds::UdpSender>(ds::UdpConfig{"127.0.0.1", receiver.port}),
                            config);
    EXPECT_EQ(sender.name(), "udp 127.0.0.1:" + std::to_string(receiver.port));
    for (std::uint64_t i = 0; i < 100; ++i) sender.offer(make_packet(i));
    sender.stop();
    for (std::uint64_t i = 0; i < 100; ++i) {
        const auto datagram = receiver.receive(5000);
        ASSERT_TRUE(datagram) << "datagram " << i << " missing";
        EXPECT_EQ(*datagram, ds::encode(make_packet(i)));
    }
    EXPECT_EQ(sender.stats().sent, 100u);
}

TEST(DownstreamUdp, ReceiverAbsentCostsDatagramsOnly) {
    int port;
    {
        UdpReceiver gone;  // a port that nobody listens on once this closes
        port = gone.port;
    }
    ds::SenderThread sender(std::make_unique<ds::UdpSender>(ds::UdpConfig{"127.0.0.1", port}));
    for (std::uint64_t i = 0; i < 50; ++i) {
        sender.offer(make_packet(i));
        std::this_thread::sleep_for(1ms);
    }
    sender.stop();
    const auto s = sender.stats();
    expect_counts_add_up(s);
    EXPECT_EQ(s.offered, 50u);
    EXPECT_GT(s.lost, 0u) << "ICMP port unreachable should surface as lost datagrams";
}

TEST(DownstreamUdp, RejectsBadConfiguration) {
    EXPECT_THROW(ds::UdpSender(ds::UdpConfig{"127.0.0.1", 0}), std::invalid_argument);
    EXPECT_THROW(ds::UdpSender(ds::UdpConfig{"", 9000}), std::invalid_argument);
    EXPECT_THROW(ds::UdpSender(ds::UdpConfig{"127.0.0.1", 70000}), std::invalid_argument);
}
