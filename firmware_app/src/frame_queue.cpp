// FrameQueue: bounded drop-oldest (or blocking) queue of captured frames and session markers.
#include "frame_queue.hpp"

namespace facecap::daemon {

FrameQueue::FrameQueue(std::size_t capacity, Overflow overflow, std::size_t max_placeholders)
    : capacity_(capacity == 0 ? 1 : capacity), overflow_(overflow), max_placeholders_(max_placeholders) {}

void FrameQueue::drop_oldest_image_locked() {
    for (auto& item : items_) {
        auto* frame = std::get_if<CapturedFrame>(&item);
        if (frame && !frame->dropped) {
            frame->drop_image();
            --images_;
            ++placeholders_;
            ++dropped_;
            break;
        }
    }
    // Bounded memory even if the consumer is stuck: discard the oldest placeholders (counted).
    for (auto it = items_.begin(); placeholders_ > max_placeholders_ && it != items_.end();) {
        auto* frame = std::get_if<CapturedFrame>(&*it);
        if (frame && frame->dropped) {
            it = items_.erase(it);
            --placeholders_;
            ++unrecorded_;
        } else {
            ++it;
        }
    }
}

bool FrameQueue::push_frame(CapturedFrame frame) {
    std::unique_lock lock(mu_);
    if (overflow_ == Overflow::Block) not_full_.wait(lock, [&] { return closed_ || images_ < capacity_; });
    if (closed_) return false;
    if (images_ >= capacity_) drop_oldest_image_locked();
    const bool has_image = !frame.dropped;
    items_.emplace_back(std::move(frame));
    if (has_image)
        ++images_;
    else
        ++placeholders_;
    ++pushed_;
    not_empty_.notify_one();
    return true;
}

bool FrameQueue::push_marker(PipelineItem marker) {
    std::lock_guard lock(mu_);
    if (closed_) return false;
    items_.push_back(std::move(marker));
    not_empty_.notify_one();
    return true;
}

std::optional<PipelineItem> FrameQueue::pop(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mu_);
    not_empty_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    PipelineItem item = std::move(items_.front());
    items_.pop_front();
    if (auto* frame = std::get_if<CapturedFrame>(&item)) {
        if (frame->dropped)
            --placeholders_;
        else
            --images_;
    }
    not_full_.notify_one();
    return item;
}

void FrameQueue::close() {
    std::lock_guard lock(mu_);
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
}

cv::Mat LumaPool::copy(const cv::Mat& src) {
    for (cv::Mat& m : images_) {
        // refcount 1: only the pool holds it (cv::Mat counts atomically, so this is safe across threads).
        if (m.u && m.u->refcount == 1 && m.rows == src.rows && m.cols == src.cols && m.type() == src.type()) {
            src.copyTo(m);
            return m;
        }
    }
    images_.emplace_back(src.rows, src.cols, src.type());
    src.copyTo(images_.back());
    return images_.back();
}

bool FrameQueue::drained() const {
    std::lock_guard lock(mu_);
    return closed_ && items_.empty();
}

FrameQueue::Stats FrameQueue::stats() const {
    std::lock_guard lock(mu_);
    return {pushed_, dropped_, unrecorded_, images_, items_.size()};
}

}  // namespace facecap::daemon
