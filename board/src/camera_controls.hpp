// The board's camera control keys (camera.auto_exposure, exposure_us, analogue_gain, frame_duration_us,
// hflip, vflip, rotation, sensor_mode, frame_step, max_frames): checks across keys, and the typed struct.
#pragma once

#include "facecap/board/config.hpp"
#include "facecap/hal/camera.hpp"

namespace facecap::board {

// Throws BoardError naming the file and key: manual exposure/gain with auto exposure on, limits out of
// order or shorter than the exposure, a malformed sensor mode, libcamera-only keys on another backend.
void validate_camera_controls(const BoardConfig& board);

// "2028x1520" or "2028x1520:12" -> the mode; nullopt when malformed.
std::optional<hal::SensorMode> parse_sensor_mode(const std::string& text);

}  // namespace facecap::board
