// FNV-1a digests of integers, doubles and images for the bit-exactness programs (same bytes on every CPU).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include <opencv2/core.hpp>

namespace facecap::test {

struct Fnv {
    std::uint64_t h = 1469598103934665603ull;
    void bytes(const void* p, std::size_t n) {
        const auto* b = static_cast<const std::uint8_t*>(p);
        for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
    }
    // Integers little-endian, whatever the host's byte order.
    void u64(std::uint64_t v) {
        std::uint8_t le[8];
        for (int i = 0; i < 8; ++i) le[i] = static_cast<std::uint8_t>(v >> (8 * i));
        bytes(le, 8);
    }
    void i32(std::int32_t v) {
        const auto u = static_cast<std::uint32_t>(v);
        const std::uint8_t le[4] = {static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(u >> 8),
                                    static_cast<std::uint8_t>(u >> 16), static_cast<std::uint8_t>(u >> 24)};
        bytes(le, 4);
    }
    void f64(double d) {
        std::uint64_t v;
        std::memcpy(&v, &d, 8);
        u64(v);
    }
    // The pixels of an 8-bit image row by row (no padding).
    void image(const cv::Mat& m) {
        for (int y = 0; y < m.rows; ++y) bytes(m.ptr(y), m.cols * m.elemSize());
    }
};

}  // namespace facecap::test
