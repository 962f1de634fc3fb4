// Queues between facecapd's threads: the capture->tracking frame queue (bounded, drop-oldest, never blocks
// a real-time producer) and a plain bounded blocking queue (tracking->recording).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

#include "pipeline_types.hpp"

namespace facecap::daemon {

// Frames with images are bounded by `capacity`. When a frame arrives and `capacity` images are waiting:
//  - DropOldest (real-time cameras): the oldest waiting image is released and its entry stays in the queue
//    as a dropped placeholder (state 3 row, packet with the last good values); push never waits.
//  - Block (replays: asfast sim or virtual time): push waits for room, so nothing is dropped.
// Markers (SessionBegin/End) are never dropped and never wait. Placeholders are small; if more than
// `max_placeholders` pile up (tracking stuck) the oldest ones are discarded and counted as unrecorded.
class FrameQueue {
  public:
    enum class Overflow { DropOldest, Block };

    struct Stats {
        std::uint64_t pushed = 0;      // frames pushed
        std::uint64_t dropped = 0;     // images dropped (placeholders made)
        std::uint64_t unrecorded = 0;  // placeholders discarded beyond max_placeholders
        std::size_t images = 0;        // images waiting now
        std::size_t entries = 0;       // entries waiting now (images, placeholders, markers)
    };

    explicit FrameQueue(std::size_t capacity, Overflow overflow = Overflow::DropOldest,
                        std::size_t max_placeholders = 65536);

    // Returns false once closed (the frame is released).
    bool push_frame(CapturedFrame frame);
    bool push_marker(PipelineItem marker);
    // The next entry in order; nullopt after `timeout`, or when closed and empty.
    std::optional<PipelineItem> pop(std::chrono::milliseconds timeout);
    // Wakes every waiter; pushes fail from now on, pop drains what is left.
    void close();
    // Closed and nothing left: the consumer may end.
    bool drained() const;

    Stats stats() const;
    Overflow overflow() const { return overflow_; }
    std::size_t capacity() const { return capacity_; }

  private:
    void drop_oldest_image_locked();

    const std::size_t capacity_;
    const Overflow overflow_;
    const std::size_t max_placeholders_;
    mutable std::mutex mu_;
    std::condition_variable not_empty_, not_full_;
    std::deque<PipelineItem> items_;
    std::size_t images_ = 0, placeholders_ = 0;
    std::uint64_t pushed_ = 0, dropped_ = 0, unrecorded_ = 0;
    bool closed_ = false;
};

// Reusable luma images for the capture thread: a frame that is a view on a device buffer is copied into
// one of these so the buffer goes back to the camera at once (a queue of views would starve a camera with
// few buffers). An image is free again when nobody but the pool holds it.
class LumaPool {
  public:
    // A copy of `src` (CV_8UC1) in a pooled image; the pool grows when every image is in use.
    cv::Mat copy(const cv::Mat& src);
    std::size_t size() const { return images_.size(); }

  private:
    std::vector<cv::Mat> images_;
};

// A bounded FIFO whose push waits for room (up to a timeout) and whose pop waits for an item.
template <class T>
class BoundedQueue {
  public:
    explicit BoundedQueue(std::size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

    // False when closed, or still full after `timeout` (the item is not queued).
    bool push(T item, std::chrono::milliseconds timeout = std::chrono::milliseconds::max()) {
        std::unique_lock lock(mu_);
        auto room = [&] { return closed_ || items_.size() < capacity_; };
        if (timeout == std::chrono::milliseconds::max())
            not_full_.wait(lock, room);
        else if (!not_full_.wait_for(lock, timeout, room))
            return false;
        if (closed_) return false;
        items_.push_back(std::move(item));
        not_empty_.notify_one();
        return true;
    }

    std::optional<T> pop(std::chrono::milliseconds timeout) {
        std::unique_lock lock(mu_);
        not_empty_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
        if (items_.empty()) return std::nullopt;
        T item = std::move(items_.front());
        items_.pop_front();
        not_full_.notify_one();
        return item;
    }

    void close() {
        std::lock_guard lock(mu_);
        closed_ = true;
        not_empty_.notify_all();
        not_full_.notify_all();
    }

    std::size_t size() const {
        std::lock_guard lock(mu_);
        return items_.size();
    }

    bool drained() const {
        std::lock_guard lock(mu_);
        return closed_ && items_.empty();
    }

  private:
    const std::size_t capacity_;
    mutable std::mutex mu_;
    std::condition_variable not_empty_, not_full_;
    std::deque<T> items_;
    bool closed_ = false;
};

}  // namespace facecap::daemon
