// facecapd's frame queue: drop-oldest with placeholders for a slow consumer, markers kept, blocking replay
// mode.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "frame_queue.hpp"

using namespace facecap::daemon;
using namespace std::chrono_literals;

namespace {

// "f<seq>" (appended, not operator+: GCC 12 -O3 warns falsely about `"f" + std::to_string(n)`).
std::string stem_of(std::uint64_t seq) {
    std::string s = "f";
    s += std::to_string(seq);
    return s;
}

CapturedFrame frame(std::uint64_t seq) {
    CapturedFrame f;
    f.seq = seq;
    f.mono_ns = static_cast<std::int64_t>(seq) * 40'000'000;
    f.stem = stem_of(seq);
    f.luma = cv::Mat(4, 4, CV_8UC1, cv::Scalar(static_cast<double>(seq % 256)));
    return f;
}

const CapturedFrame& as_frame(const std::optional<PipelineItem>& item) {
    static const CapturedFrame none;
    if (!item || !std::holds_alternative<CapturedFrame>(*item)) {
        ADD_FAILURE() << "expected a frame";
        return none;
    }
    return std::get<CapturedFrame>(*item);
}

}  // namespace

TEST(FacecapdFrameQueue, FullQueueDropsTheOldestImageAndKeepsItsPlace) {
    FrameQueue q(3, FrameQueue::Overflow::DropOldest);
    for (std::uint64_t i = 0; i < 10; ++i) ASSERT_TRUE(q.push_frame(frame(i)));
    const FrameQueue::Stats s = q.stats();
    EXPECT_EQ(s.pushed, 10u);
    EXPECT_EQ(s.dropped, 7u);
    EXPECT_EQ(s.images, 3u);
    EXPECT_EQ(s.entries, 10u);
    for (std::uint64_t i = 0; i < 10; ++i) {
        auto item = q.pop(0ms);
        const CapturedFrame& f = as_frame(item);
        EXPECT_EQ(f.seq, i);
        EXPECT_EQ(f.stem, stem_of(i));  // a placeholder keeps what its row needs
        EXPECT_EQ(f.dropped, i < 7) << i;
        EXPECT_EQ(f.luma.empty(), i < 7) << i;
        if (!f.dropped) {
            EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), i);
        }
    }
    EXPECT_FALSE(q.pop(0ms).has_value());
}

TEST(FacecapdFrameQueue, SlowConsumerDropsTheOldestAndCountsIt) {
    // The consumer takes one frame, then stalls until the producer has pushed all 40: the producer must
    // never wait, and everything beyond the 3 waiting images becomes a counted placeholder.
    FrameQueue q(3, FrameQueue::Overflow::DropOldest);
    std::atomic<bool> produced{false};
    std::vector<CapturedFrame> got;
    std::thread consumer([&] {
        for (;;) {
            auto item = q.pop(50ms);
            if (!item) {
                if (q.drained()) break;
                continue;
            }
            got.push_back(std::get<CapturedFrame>(std::move(*item)));
            while (got.size() == 1 && !produced) std::this_thread::sleep_for(1ms);
        }
    });
    // Wait until the consumer holds frame 0, so the count below is exact.
    ASSERT_TRUE(q.push_frame(frame(0)));
    while (q.stats().entries != 0) std::this_thread::sleep_for(1ms);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::uint64_t i = 1; i < 40; ++i) ASSERT_TRUE(q.push_frame(frame(i)));
    const auto push_time = std::chrono::steady_clock::now() - t0;
    EXPECT_EQ(q.stats().dropped, 36u);  // 39 pushed while stalled, 3 kept
    produced = true;
    q.close();
    consumer.join();
    EXPECT_LT(push_time, 2s);  // never waited for the stalled consumer
    ASSERT_EQ(got.size(), 40u);
    std::uint64_t placeholders = 0;
    for (std::uint64_t i = 0; i < 40; ++i) {
        EXPECT_EQ(got[i].seq, i);
        placeholders += got[i].dropped;
    }
    EXPECT_EQ(placeholders, 36u);
    EXPECT_FALSE(got[0].dropped);
    EXPECT_FALSE(got[39].dropped);
}

TEST(FacecapdFrameQueue, SessionMarkersAreNeverDropped) {
    FrameQueue q(1, FrameQueue::Overflow::DropOldest);
    SessionBegin b;
    b.number = 7;
    ASSERT_TRUE(q.push_marker(b));
    for (std::uint64_t i = 0; i < 3; ++i) ASSERT_TRUE(q.push_frame(frame(i)));
    ASSERT_TRUE(q.push_marker(SessionEnd{"stop", 0, 0}));
    auto first = q.pop(0ms);
    ASSERT_TRUE(first && std::holds_alternative<SessionBegin>(*first));
    EXPECT_EQ(std::get<SessionBegin>(*first).number, 7u);
    EXPECT_TRUE(as_frame(q.pop(0ms)).dropped);
    EXPECT_TRUE(as_frame(q.pop(0ms)).dropped);
    EXPECT_FALSE(as_frame(q.pop(0ms)).dropped);
    auto last = q.pop(0ms);
    ASSERT_TRUE(last && std::holds_alternative<SessionEnd>(*last));
    EXPECT_EQ(std::get<SessionEnd>(*last).reason, "stop");
}

TEST(FacecapdFrameQueue, BlockModeWaitsForRoomAndDropsNothing) {
    FrameQueue q(2, FrameQueue::Overflow::Block);
    ASSERT_TRUE(q.push_frame(frame(0)));
    ASSERT_TRUE(q.push_frame(frame(1)));
    std::atomic<bool> pushed{false};
    std::thread producer([&] {
        q.push_frame(frame(2));
        pushed = true;
    });
    std::this_thread::sleep_for(100ms);
    EXPECT_FALSE(pushed);  // full: the replay producer waits
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 0u);
    producer.join();
    EXPECT_TRUE(pushed);
    EXPECT_EQ(q.stats().dropped, 0u);
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 1u);
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 2u);
}

TEST(FacecapdFrameQueue, PlaceholdersAreBoundedAndTheExcessCounted) {
    FrameQueue q(1, FrameQueue::Overflow::DropOldest, 2);
    for (std::uint64_t i = 0; i < 10; ++i) q.push_frame(frame(i));
    const FrameQueue::Stats s = q.stats();
    EXPECT_EQ(s.dropped, 9u);
    EXPECT_EQ(s.unrecorded, 7u);
    EXPECT_EQ(s.entries, 3u);
    // The newest placeholders and the image survive, in order.
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 7u);
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 8u);
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 9u);
}

TEST(FacecapdFrameQueue, CloseRefusesPushesAndDrains) {
    FrameQueue q(4);
    q.push_frame(frame(0));
    q.close();
    EXPECT_FALSE(q.push_frame(frame(1)));
    EXPECT_FALSE(q.push_marker(SessionEnd{}));
    EXPECT_FALSE(q.drained());
    EXPECT_EQ(as_frame(q.pop(0ms)).seq, 0u);
    EXPECT_TRUE(q.drained());
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_FALSE(q.pop(5s).has_value());  // closed and empty: returns at once
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
}

TEST(FacecapdBoundedQueue, PushTimesOutWhenFullAndCloseWakesWaiters) {
    BoundedQueue<int> q(1);
    EXPECT_TRUE(q.push(1));
    EXPECT_FALSE(q.push(2, 20ms));
    std::thread waiter([&] { EXPECT_FALSE(q.push(3)); });
    std::this_thread::sleep_for(20ms);
    q.close();
    waiter.join();
    EXPECT_EQ(q.pop(0ms), 1);
    EXPECT_TRUE(q.drained());
}

TEST(FacecapdLumaPool, CopiesAreReusedOnceReleased) {
    LumaPool pool;
    cv::Mat device(8, 8, CV_8UC1, cv::Scalar(7));
    cv::Mat a = pool.copy(device);
    cv::Mat b = pool.copy(device);  // `a` is still held: a second image
    EXPECT_EQ(pool.size(), 2u);
    EXPECT_NE(a.data, b.data);
    EXPECT_NE(a.data, device.data);
    EXPECT_EQ(a.at<std::uint8_t>(3, 3), 7);
    const std::uint8_t* freed = a.data;
    a.release();
    device.setTo(9);
    cv::Mat c = pool.copy(device);  // reuses the released one, with the new pixels
    EXPECT_EQ(pool.size(), 2u);
    EXPECT_EQ(c.data, freed);
    EXPECT_EQ(c.at<std::uint8_t>(0, 0), 9);
    EXPECT_EQ(b.at<std::uint8_t>(0, 0), 7);  // a held copy is never overwritten
}
