// Turning a board file into HAL objects: the camera (undistorting when calibration.enabled) and the GPIO.
#pragma once

#include <memory>

#include "facecap/board/calibration.hpp"
#include "facecap/board/config.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/gpio.hpp"

namespace facecap::board {

hal::CameraConfig camera_config(const BoardConfig& board);
// camera.auto_exposure, exposure_us, analogue_gain, frame_duration_us, hflip, vflip, rotation, sensor_mode.
hal::CameraControls camera_controls(const BoardConfig& board);
hal::CameraOptions camera_options(const BoardConfig& board, hal::Clock& clock,
                                  std::shared_ptr<hal::FrameGenerator> synthetic = nullptr);
// Opens camera.backend and configures it (not started). With a `synthetic` generator the sim camera
// renders frames instead of reading camera.sim.path. When calibration.enabled, frames come undistorted.
// Throws hal::CameraError (prefixed with the board file) or BoardError.
std::unique_ptr<hal::Camera> make_camera(const BoardConfig& board, hal::Clock& clock,
                                         std::shared_ptr<hal::FrameGenerator> synthetic = nullptr);

hal::GpioOptions gpio_options(const BoardConfig& board, hal::Clock& clock);
// Opens gpio.backend. Throws hal::GpioError (prefixed with the board file) or BoardError. A sim GPIO made
// here has no camera timeline: a script with frame: or end items needs make_devices.
std::unique_ptr<hal::Gpio> make_gpio(const BoardConfig& board, hal::Clock& clock);

// The board's camera and button, as the application uses them. With the sim GPIO the two are linked by a
// hal::SimTimeline (the camera announces its frames, the script waits on them), whatever the camera is.
struct Devices {
    std::unique_ptr<hal::Camera> camera;
    std::unique_ptr<hal::Gpio> gpio;
};
// Throws what make_camera and make_gpio throw.
Devices make_devices(const BoardConfig& board, hal::Clock& clock,
                     std::shared_ptr<hal::FrameGenerator> synthetic = nullptr);

// A camera whose frames are undistorted copies of another camera's (the inner buffer is returned at once).
std::unique_ptr<hal::Camera> make_undistorting_camera(std::unique_ptr<hal::Camera> inner,
                                                      const Calibration& calibration);

}  // namespace facecap::board
