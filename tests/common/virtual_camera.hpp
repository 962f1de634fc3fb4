// libcamera's `virtual` pipeline handler as a test camera (libcamera >= 0.4, the trixie stage): writes its
// configuration, one camera playing DIR/0.jpg, 1.jpg, ..., and removes it again. libcamera reads the file from
// a fixed path when a camera manager starts, so one test process at a time holds it (flock on a lock file);
// a child process (facecapd) started while it is held sees the same camera.
#pragma once

#include <sys/file.h>

#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace facecap::test {

inline const std::filesystem::path kVirtualCameraConfig = "/usr/share/libcamera/pipeline/virtual/virtual.yaml";

// Links (or copies, where links are refused) `images[i]` to `dir/i.jpg`: the handler plays them by number.
inline void number_frames(const std::vector<std::filesystem::path>& images, const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir);
    for (std::size_t i = 0; i < images.size(); ++i) {
        const auto to = dir / (std::to_string(i) + ".jpg");
        std::error_code ec;
        std::filesystem::create_symlink(images[i], to, ec);
        if (ec) std::filesystem::copy_file(images[i], to);
    }
}

class VirtualCameraConfig {
  public:
    // One camera `id` of `width`x`height` at `fps` playing `frames_dir`/0.jpg, 1.jpg, ...
    VirtualCameraConfig(const std::filesystem::path& frames_dir, const std::string& id = "Virtual0",
                        const std::string& model = "facecap test face", int width = 720, int height = 576,
                        int fps = 25) {
        lock_ = ::open("/run/facecap-libcamera-virtual.lock", O_CREAT | O_RDWR | O_CLOEXEC, 0644);
        if (lock_ < 0 || ::flock(lock_, LOCK_EX) != 0)
            throw std::runtime_error("cannot lock /run/facecap-libcamera-virtual.lock");
        std::filesystem::create_directories(kVirtualCameraConfig.parent_path());
        std::ofstream(kVirtualCameraConfig) << "%YAML 1.1\n---\n\"" << id << "\":\n  supported_formats:\n"
                                            << "  - width: " << width << "\n    height: " << height
                                            << "\n    frame_rates:\n    - " << fps << "\n  frames:\n    path: \""
                                            << frames_dir.string() << "/\"\n  model: \"" << model << "\"\n";
    }
    ~VirtualCameraConfig() {
        std::error_code ec;
        std::filesystem::remove(kVirtualCameraConfig, ec);
        ::flock(lock_, LOCK_UN);
        ::close(lock_);
    }
    VirtualCameraConfig(const VirtualCameraConfig&) = delete;
    VirtualCameraConfig& operator=(const VirtualCameraConfig&) = delete;

  private:
    int lock_ = -1;
};

}  // namespace facecap::test
