// Exact triangle rasteriser on Q16.16 integer vertices with the top-left fill rule (shared by the LUT and
// renderer).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace facecap::tracker::internal {

// A triangle with vertices in Q16.16 (int64 for headroom), oriented so area2 = (b-a) x (c-a) > 0 (y down).
struct RasterTriangle {
    std::int64_t x[3], y[3];
    std::int64_t area2() const { return (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]); }
};

inline std::int64_t to_q16(double v) {
    return std::llround(v * 65536.0);
}

// Edge i -> j is "owned" (a pixel centre exactly on it is inside) if it goes up, or is horizontal going
// right. The reversed edge of a neighbour gets the opposite answer, so a pixel on a shared edge belongs to
// one side.
inline bool owns_edge(std::int64_t dx, std::int64_t dy) {
    return dy < 0 || (dy == 0 && dx > 0);
}

// Calls on_pixel(x, y, e0, e1, e2) for every pixel centre (x, y) of a width x height grid inside the
// triangle, where e_i = the edge function opposite vertex i (Q32 units; e0 + e1 + e2 = area2, e_i / area2 =
// weight of vertex i). Does nothing for area2 <= 0. Coordinates must stay within +-2^30 (Q16.16 of +-16384
// px).
template <class OnPixel>
void rasterize(const RasterTriangle& t, int width, int height, OnPixel&& on_pixel) {
    const std::int64_t area2 = t.area2();
    if (area2 <= 0) return;
    const std::int64_t one = 65536;
    auto ceil_px = [&](std::int64_t v) { return static_cast<int>((v + one - 1) >> 16); };
    auto floor_px = [&](std::int64_t v) { return static_cast<int>(v >> 16); };
    const int x0 = std::max(0, ceil_px(std::min({t.x[0], t.x[1], t.x[2]})));
    const int x1 = std::min(width - 1, floor_px(std::max({t.x[0], t.x[1], t.x[2]})));
    const int y0 = std::max(0, ceil_px(std::min({t.y[0], t.y[1], t.y[2]})));
    const int y1 = std::min(height - 1, floor_px(std::max({t.y[0], t.y[1], t.y[2]})));
    if (x0 > x1 || y0 > y1) return;
    // Edge k runs from vertex (k+1)%3 to (k+2)%3 and is opposite vertex k.
    std::int64_t dx[3], dy[3], bias[3];
    for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        dx[k] = t.x[j] - t.x[i];
        dy[k] = t.y[j] - t.y[i];
        bias[k] = owns_edge(dx[k], dy[k]) ? 0 : 1;  // e >= bias: strict for edges not owned
    }
    for (int py = y0; py <= y1; ++py) {
        const std::int64_t qy = std::int64_t{py} << 16;
        for (int px = x0; px <= x1; ++px) {
            const std::int64_t qx = std::int64_t{px} << 16;
            std::int64_t e[3];
            bool inside = true;
            for (int k = 0; k < 3; ++k) {
                const int i = (k + 1) % 3;
                e[k] = dx[k] * (qy - t.y[i]) - dy[k] * (qx - t.x[i]);
                inside = inside && e[k] >= bias[k];
            }
            if (inside) on_pixel(px, py, e[0], e[1], e[2]);
        }
    }
}

}  // namespace facecap::tracker::internal
