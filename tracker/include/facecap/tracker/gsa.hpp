// GSA parameter files (thesis Table 3.1): global motion, shape and animation values of one fitted face.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace facecap::tracker {

// Values are float32 so that printing with %.9g and reading back is exact.
struct Gsa {
    float tx = 0, ty = 0, tz = 0;  // translation, pixels; tz is always 0 (weak perspective)
    float rx = 0, ry = 0, rz = 0;  // rotation, degrees (docs/model.md)
    float zx = 1, zy = 1, zz = 1;  // scale, pixels per model unit; the three are equal
    std::vector<float> shape;      // every shape unit of the model, file order (0 where not fitted)
    std::vector<float> animation;  // every animation unit of the model, file order (0 where not tracked)

    bool operator==(const Gsa&) const = default;
};

// Throws InputError naming `source`, the line and the problem.
Gsa parse_gsa(std::string_view text, const std::string& source);
Gsa read_gsa(const std::filesystem::path& path);
std::string format_gsa(const Gsa& gsa);
// Writes via a temporary file and rename, so a reader never sees half a file.
void write_gsa(const std::filesystem::path& path, const Gsa& gsa);

}  // namespace facecap::tracker
