// Factories of the built-in camera and GPIO backends, registered by name in camera.cpp and gpio.cpp.
#pragma once

#include <memory>
#include <vector>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/gpio.hpp"

namespace facecap::hal::internal {

std::unique_ptr<Camera> make_sim_camera(const CameraOptions& options);
std::unique_ptr<Camera> make_v4l2_camera(const CameraOptions& options);
std::unique_ptr<Camera> make_libcamera_camera(const CameraOptions& options);
std::vector<CameraInfo> list_v4l2_cameras();
std::vector<CameraInfo> list_libcamera_cameras();  // libcamera_camera.cpp

std::unique_ptr<Gpio> make_sim_gpio(const GpioOptions& options);
std::unique_ptr<Gpio> make_gpiod_gpio(const GpioOptions& options);

}  // namespace facecap::hal::internal
