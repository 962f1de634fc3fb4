// SenderThread: bounded drop-oldest queue, connect with capped exponential backoff, optional rate decimation.
#include "facecap/downstream/sender_thread.hpp"

#include "facecap/downstream/internal/json_text.hpp"
#include "facecap/downstream/schema.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace facecap::downstream {

using Clock = std::chrono::steady_clock;

std::chrono::milliseconds backoff_delay(int failures, std::chrono::milliseconds initial,
                                        std::chrono::milliseconds max) {
    auto delay = std::max(initial, std::chrono::milliseconds(1));
    for (int i = 1; i < failures && delay < max; ++i) delay *= 2;
    return std::min(delay, max);
}

std::string to_json(const std::string& name, const SenderStats& stats) {
    std::string quoted;
    internal::append_json_string(quoted, name);
    char numbers[320];
    std::snprintf(numbers, sizeof numbers,
                  "\"sent\":%llu,\"lost\":%llu,\"decimated\":%llu,\"offered\":%llu,\"connects\":%llu,"
                  "\"connect_failures\":%llu}",
                  static_cast<unsigned long long>(stats.sent), static_cast<unsigned long long>(stats.lost),
                  static_cast<unsigned long long>(stats.decimated),
                  static_cast<unsigned long long>(stats.offered),
                  static_cast<unsigned long long>(stats.connects),
                  static_cast<unsigned long long>(stats.connect_failures));
    return "{\"name\":" + quoted + "," + numbers;
}

namespace {
SenderConfig checked(SenderConfig config) {
    if (config.queue_capacity == 0)
        throw std::invalid_argument("SenderConfig: queue_capacity must be at least 1");
    if (!(config.max_rate_hz >= 0)) throw std::invalid_argument("SenderConfig: max_rate_hz must be >= 0");
    if (config.full_wait.count() < 0) throw std::invalid_argument("SenderConfig: full_wait must be >= 0");
    if (config.backoff_max < config.backoff_initial)
        throw std::invalid_argument("SenderConfig: backoff_max is below backoff_initial");
    return config;
}
std::unique_ptr<Transport> non_null(std::unique_ptr<Transport> transport) {
    if (!transport) throw std::invalid_argument("SenderThread: no transport");
    return transport;
}
}  // namespace

SenderThread::SenderThread(std::unique_ptr<Transport> transport, SenderConfig config)
    : transport_(non_null(std::move(transport))),
      config_(checked(config)),
      name_(transport_->name()),
      ring_(config_.queue_capacity),
      sizes_(config_.queue_capacity, 0) {
    thread_ = std::thread([this] { run(); });
}

SenderThread::~SenderThread() {
    stop();
}

bool SenderThread::offer(const ParamPacket& packet) {
    std::array<std::uint8_t, kPacketSize> image;
    encode_into(packet, image);
    return offer_encoded(image);
}

bool SenderThread::offer_encoded(std::span<const std::uint8_t> bytes) {
    {
        std::unique_lock lock(mu_);
        ++stats_.offered;
        if (stopping_ || !is_packet_image(bytes)) {
            ++stats_.lost;
            return false;
        }
        const std::size_t capacity = ring_.size();
        // Lossless replay waits for a slow peer, never for a dead one (its last connect or send failed):
        // that one is down, its packets are dropped at once and counted lost (issue 22).
        if (count_ == capacity && config_.full_wait.count() > 0 && failures_ == 0)
            room_cv_.wait_for(lock, config_.full_wait,
                              [&] { return stopping_ || count_ < capacity || failures_ > 0; });
        if (stopping_) {
            ++stats_.lost;
            return false;
        }
        if (count_ == capacity) {  // full: the oldest makes room
            head_ = (head_ + 1) % capacity;
            --count_;
            ++stats_.lost;
        }
        const std::size_t slot = (head_ + count_) % capacity;
        std::memcpy(ring_[slot].data(), bytes.data(), bytes.size());
        sizes_[slot] = bytes.size();
        ++count_;
    }
    cv_.notify_one();
    return true;
}

void SenderThread::stop() {
    std::lock_guard stop_lock(stop_mu_);
    {
        std::lock_guard lock(mu_);
        if (!stopping_) {
            stopping_ = true;
            drain_deadline_ = Clock::now() + config_.drain_timeout;
        }
    }
    cv_.notify_all();
    room_cv_.notify_all();
    if (thread_.joinable()) thread_.join();
}

SenderStats SenderThread::stats() const {
    std::lock_guard lock(mu_);
    SenderStats copy = stats_;
    copy.queued = count_;
    return copy;
}

void SenderThread::connect_once(std::unique_lock<std::mutex>& lock, TimePoint& retry_at) {
    lock.unlock();
    const bool ok = transport_->connect();
    const std::string error = ok ? std::string() : transport_->last_error();
    lock.lock();
    if (ok) {
        ++stats_.connects;  // up, but not healthy again before a packet went through
    } else {
        ++stats_.connect_failures;
        stats_.last_error = error;
        retry_at = Clock::now() + backoff_delay(++failures_, config_.backoff_initial, config_.backoff_max);
        stats_.down = true;
        room_cv_.notify_all();
    }
    stats_.connected = ok;
}

std::size_t SenderThread::take_next(bool newest_only) {
    const std::size_t capacity = ring_.size();
    std::size_t index;
    if (newest_only) {
        index = (head_ + count_ - 1) % capacity;
        stats_.decimated += count_ - 1;
        head_ = 0;
        count_ = 0;
    } else {
        index = head_;
        head_ = (head_ + 1) % capacity;
        --count_;
    }
    return index;
}

void SenderThread::record_send(bool ok, bool still_up, const std::string& error, TimePoint started,
                               Clock::duration interval, TimePoint& retry_at, TimePoint& next_slot) {
    next_slot = started + interval;
    if (ok) {
        ++stats_.sent;
        failures_ = 0;
        stats_.down = false;
        return;
    }
    ++stats_.lost;
    stats_.last_error = error;
    stats_.connected = still_up;
    stats_.down = true;
    room_cv_.notify_all();
    // A link that just broke is retried at once; a peer failing again and again (timeouts: accepts but never
    // answers) only after the backoff, for the reconnect and for the next send alike.
    const auto hold = ++failures_ == 1 ? Clock::duration::zero()
                                        : std::chrono::duration_cast<Clock::duration>(backoff_delay(
                                              failures_ - 1, config_.backoff_initial, config_.backoff_max));
    retry_at = Clock::now() + hold;
    next_slot = std::max(next_slot, retry_at);
}

void SenderThread::run() {
    std::vector<std::uint8_t> buffer;
    buffer.reserve(kMaxPacketSize);  // resized per packet within this capacity: no allocation
    const auto interval = config_.max_rate_hz > 0
                              ? std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(1.0 / config_.max_rate_hz))
                              : Clock::duration::zero();
    Clock::time_point retry_at{};
    Clock::time_point next_slot{};

    std::unique_lock lock(mu_);
    for (;;) {
        const bool up = transport_->connected();
        // Draining at stop: while packets wait and time is left; a down link gets one more connect attempt
        // only if one is due anyway (stop never sits out a backoff).
        if (stopping_ && (count_ == 0 || Clock::now() >= drain_deadline_ || (!up && Clock::now() < retry_at)))
            break;

        if (!up) {
            if (Clock::now() < retry_at)
                cv_.wait_until(lock, retry_at, [this] { return stopping_; });
            else
                connect_once(lock, retry_at);
            continue;
        }
        if (count_ == 0) {
            cv_.wait(lock, [this] { return stopping_ || count_ > 0; });
            continue;
        }
        // Rate rule, or the backoff of a failing peer: wait for the next slot (not when stopping: the final
        // frame goes out at once).
        if (!stopping_ && Clock::now() < next_slot) {
            cv_.wait_until(lock, next_slot, [this] { return stopping_; });
            continue;
        }

        const std::size_t index = take_next(interval > Clock::duration::zero());
        buffer.resize(sizes_[index]);
        std::memcpy(buffer.data(), ring_[index].data(), sizes_[index]);
        lock.unlock();
        room_cv_.notify_all();

        const auto started = Clock::now();
        const bool ok = transport_->send(buffer);
        const bool still_up = transport_->connected();
        const std::string error = ok ? std::string() : transport_->last_error();

        lock.lock();
        record_send(ok, still_up, error, started, interval, retry_at, next_slot);
    }
    stats_.lost += count_;  // never sent: link down or drain time over
    head_ = 0;
    count_ = 0;
    lock.unlock();
    transport_->disconnect();
    lock.lock();
    stats_.connected = false;
}

}  // namespace facecap::downstream
