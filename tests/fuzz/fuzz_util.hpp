// Shared by the libFuzzer targets: inputs as files in a private folder under /dev/shm (parsers that read
// files get real files, fsync is cheap there), and the rule that only a documented error type may escape
// (anything else, e.g. std::out_of_range or std::bad_alloc, is an uncaught exception: a crash to fix).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace facecap::fuzz {

// Removed when the process ends normally (a crash leaves it for a look).
struct ScratchDir {
    std::filesystem::path path;
    ScratchDir() {
        const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
        path = base / ("facecap_fuzz_" + std::to_string(::getpid()));
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~ScratchDir() {
        std::error_code ec;
        std::filesystem::remove_all(path, ec);
    }
};

inline const std::filesystem::path& scratch_dir() {
    static const ScratchDir dir;
    return dir.path;
}

inline std::filesystem::path write_file(const std::string& name, std::string_view bytes) {
    const auto path = scratch_dir() / name;
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
    return {reinterpret_cast<const char*>(data), size};
}

// Splits an input into parts at a separator line "\n--8<--\n" (the seeds use it to hold several files).
inline std::vector<std::string_view> split_parts(std::string_view all, std::size_t max_parts) {
    static constexpr std::string_view kSep = "\n--8<--\n";
    std::vector<std::string_view> parts;
    while (parts.size() + 1 < max_parts) {
        const auto at = all.find(kSep);
        if (at == std::string_view::npos) break;
        parts.push_back(all.substr(0, at));
        all.remove_prefix(at + kSep.size());
    }
    parts.push_back(all);
    return parts;
}

}  // namespace facecap::fuzz
