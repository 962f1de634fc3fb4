// Big-endian (Modbus order) stores and loads of integers and float32 into byte buffers.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>

namespace facecap::downstream::internal {

template <typename U>
inline void store_be(std::uint8_t* p, U value) {
    for (std::size_t i = 0; i < sizeof(U); ++i)
        p[i] = static_cast<std::uint8_t>(value >> (8 * (sizeof(U) - 1 - i)));
}

template <typename U>
inline U load_be(const std::uint8_t* p) {
    U value = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) value = static_cast<U>((value << 8) | p[i]);
    return value;
}

inline void store_f32_be(std::uint8_t* p, float f) {
    store_be<std::uint32_t>(p, std::bit_cast<std::uint32_t>(f));
}
inline float load_f32_be(const std::uint8_t* p) {
    return std::bit_cast<float>(load_be<std::uint32_t>(p));
}

}  // namespace facecap::downstream::internal
