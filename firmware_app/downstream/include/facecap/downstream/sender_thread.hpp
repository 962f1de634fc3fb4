// SenderThread: owns one Transport and feeds it from a bounded queue on its own thread; offer() never blocks.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/transport.hpp"

namespace facecap::downstream {

struct SenderConfig {
    std::size_t queue_capacity = 8;  // packets waiting; when full the oldest is dropped (counted lost)
    // 0: send every packet in order. > 0: at most this many sends per second, each taking the NEWEST queued
    // packet and discarding the older ones (counted `decimated`), the rule for Modbus RTU (docs/protocol.md).
    double max_rate_hz = 0;
    std::chrono::milliseconds backoff_initial{100};  // delay after the first failed connect
    std::chrono::milliseconds backoff_max{5000};     // doubling stops here
    std::chrono::milliseconds drain_timeout{1000};   // stop() keeps sending queued packets this long at most
    // 0 (live): a full queue drops its oldest at once. > 0 (lossless replay, where frames come faster than
    // real time): offer() first waits this long for the sender to make room, then drops the oldest. Only
    // for a live peer: once a connect or a send has failed (refused, timed out) the peer is down and a full
    // queue drops at once, until a send goes through again.
    std::chrono::milliseconds full_wait{0};
};

// Counters of one transport. After stop(): offered == sent + lost + decimated.
struct SenderStats {
    std::uint64_t offered = 0;  // packets given to offer()
    std::uint64_t sent = 0;     // delivered (Transport::send returned true)
    std::uint64_t lost = 0;     // dropped: queue overflow, failed send, link down at stop, offered after stop
    std::uint64_t decimated = 0;         // skipped by the max_rate_hz rule (a newer packet was sent instead)
    std::uint64_t connects = 0;          // successful connect() calls
    std::uint64_t connect_failures = 0;  // failed connect() calls
    std::size_t queued = 0;              // waiting right now
    bool connected = false;
    bool down = false;  // the last connect or send failed: full_wait no longer applies until a send succeeds
    std::string last_error;
};

// {"name":...,"sent":N,"lost":N,"decimated":N,"offered":N,"connects":N,"connect_failures":N} for
// summary.json.
std::string to_json(const std::string& name, const SenderStats& stats);

// Delay before connect attempt number `failures + 1` after `failures` consecutive failures (failures >= 1):
// initial * 2^(failures-1), capped at max.
std::chrono::milliseconds backoff_delay(int failures, std::chrono::milliseconds initial,
                                        std::chrono::milliseconds max);

class SenderThread {
  public:
    // Starts the thread at once; it connects (with backoff) and sends whatever is offered.
    explicit SenderThread(std::unique_ptr<Transport> transport, SenderConfig config = {});
    ~SenderThread();  // stop()
    SenderThread(const SenderThread&) = delete;
    SenderThread& operator=(const SenderThread&) = delete;

    // Never blocks on I/O: encodes, copies into the queue under a mutex held only for that copy, wakes the
    // sender (with full_wait > 0 a full queue first waits at most full_wait for room). Returns false (and
    // counts the packet lost) only after stop(). No allocation.
    bool offer(const ParamPacket& packet);
    // Same for an image already made by encode()/encode_into() or encode_v2_into() (encode once, offer to
    // every transport). Anything else (is_packet_image() false) is refused (false, counted lost).
    bool offer_encoded(std::span<const std::uint8_t> bytes);

    // Stops accepting, sends what is queued for at most drain_timeout (only while the link is up), counts
    // the rest lost, disconnects and joins. Idempotent; also called by the destructor.
    void stop();

    SenderStats stats() const;
    const std::string& name() const { return name_; }

  private:
    using Image = std::array<std::uint8_t, kMaxPacketSize>;  // a version-1 or -2 image, its size beside
    using TimePoint = std::chrono::steady_clock::time_point;
    void run();
    // The pieces of run(), each called with mu_ held through `lock`:
    // one connect attempt of a link that is down (mu_ released while connecting);
    void connect_once(std::unique_lock<std::mutex>& lock, TimePoint& retry_at);
    // the ring slot to send next: the newest when rate-limited (everything older superseded), else the oldest;
    std::size_t take_next(bool newest_only);
    // the outcome of one send started at `started`.
    void record_send(bool ok, bool still_up, const std::string& error, TimePoint started,
                     std::chrono::steady_clock::duration interval, TimePoint& retry_at, TimePoint& next_slot);

    std::unique_ptr<Transport> transport_;
    const SenderConfig config_;
    const std::string name_;

    mutable std::mutex mu_;
    std::condition_variable cv_;       // the sender: a packet is queued, or stop
    std::condition_variable room_cv_;  // offer() under full_wait: a slot was freed, or stop
    std::vector<Image> ring_;  // capacity queue_capacity, preallocated
    std::vector<std::size_t> sizes_;  // bytes of each ring slot
    std::size_t head_ = 0, count_ = 0;
    bool stopping_ = false;
    int failures_ = 0;  // consecutive failed connects and sends (a send that goes through resets it)
    std::chrono::steady_clock::time_point drain_deadline_{};
    SenderStats stats_;  // guarded by mu_

    std::mutex stop_mu_;
    std::thread thread_;
};

}  // namespace facecap::downstream
