// The simulated board's timeline: the frames the application has received and the end of a finite stream.
// The sim GPIO's script ("start@frame:0, stop@end") waits on it; announce_frames() makes any camera write it,
// so that a script can drive takes on the sim camera and on a real one (libcamera's virtual camera) alike.
// The board's factory links the two (board::make_devices); the application never sees it. Thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>

#include "facecap/hal/camera.hpp"

namespace facecap::hal {

class SimTimeline {
  public:
    // Frame `sequence` reached the application (a frame the camera dropped is never announced).
    void frame(std::uint64_t sequence);
    // The camera's finite source is over.
    void end_of_stream();
    // The highest sequence announced so far, nullopt before the first frame.
    std::optional<std::uint64_t> last_frame() const;
    bool ended() const;

  private:
    mutable std::mutex mu_;
    std::optional<std::uint64_t> last_;
    bool ended_ = false;
};

// `camera`, announcing each frame it delivers and its end of stream on `timeline` (everything else is the
// camera's own: backend, config, stats, errors).
std::unique_ptr<Camera> announce_frames(std::unique_ptr<Camera> camera, std::shared_ptr<SimTimeline> timeline);

}  // namespace facecap::hal
