// The libcamera backend's process-wide camera manager (libcamera allows one per process), for the backend,
// list_cameras() and the tests that drive a libcamera camera's own signals.
#pragma once

#include <libcamera/camera_manager.h>

#include <memory>
#include <vector>

#include "facecap/hal/camera.hpp"

namespace facecap::hal::internal {

// Started on first use, stopped when the last holder lets it go. Throws CameraError when it cannot start.
std::shared_ptr<libcamera::CameraManager> libcamera_manager();

}  // namespace facecap::hal::internal
