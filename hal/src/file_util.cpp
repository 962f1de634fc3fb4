// Whole-file reads and atomic writes for the image readers and writers.
#include "facecap/hal/internal/file_util.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "facecap/hal/image_io.hpp"

namespace facecap::hal::internal {

std::vector<std::uint8_t> read_file(const std::filesystem::path& file) {
    std::error_code ec;
    const auto status = std::filesystem::status(file, ec);
    if (!std::filesystem::exists(status)) throw ImageError(file.string(), "file not found");
    if (std::filesystem::is_directory(status))
        throw ImageError(file.string(), "is a directory, not an image");
    std::FILE* f = std::fopen(file.c_str(), "rb");
    if (!f) throw ImageError(file.string(), std::string("cannot open: ") + std::strerror(errno));
    std::vector<std::uint8_t> bytes;
    std::uint8_t chunk[1 << 16];
    std::size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof chunk, f)) > 0) bytes.insert(bytes.end(), chunk, chunk + n);
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) throw ImageError(file.string(), "read error");
    return bytes;
}

void write_file(const std::filesystem::path& file, const std::uint8_t* data, std::size_t size) {
    const std::filesystem::path tmp = file.string() + ".tmp";
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw ImageError(file.string(), std::string("cannot create: ") + std::strerror(errno));
    const bool wrote = std::fwrite(data, 1, size, f) == size;
    const bool closed = std::fclose(f) == 0;
    if (!wrote || !closed) {
        std::remove(tmp.c_str());
        throw ImageError(file.string(), "write failed (disk full?)");
    }
    if (std::rename(tmp.c_str(), file.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        std::remove(tmp.c_str());
        throw ImageError(file.string(), "cannot rename into place: " + why);
    }
}

}  // namespace facecap::hal::internal
