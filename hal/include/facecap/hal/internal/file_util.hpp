// Whole-file reads and writes that throw ImageError naming the file and the system's reason.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace facecap::hal::internal {

// Throws ImageError: "file not found", "is a directory", "cannot open: <strerror>", "read error".
std::vector<std::uint8_t> read_file(const std::filesystem::path& file);
// Writes to "<file>.tmp" and renames over `file`, so a reader never sees a half-written image.
void write_file(const std::filesystem::path& file, const std::uint8_t* data, std::size_t size);

}  // namespace facecap::hal::internal
