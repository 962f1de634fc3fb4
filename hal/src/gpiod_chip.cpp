// The libgpiod-independent part of the gpiod seam: which chip a board file names, and line range checks.
#include <algorithm>

#include "facecap/hal/internal/gpiod_compat.hpp"

namespace facecap::hal::internal::gpiod_seam {
namespace {
bool all_digits(const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

std::string resolve_chip(const std::string& name, const std::vector<ChipEntry>& present) {
    if (!name.empty() && name.front() == '/') return name;
    if (all_digits(name)) return "/dev/gpiochip" + name;
    if (name.rfind("gpiochip", 0) == 0 && all_digits(name.substr(8))) return "/dev/" + name;
    for (const auto& c : present)
        if (c.label == name) return c.path;
    std::string list;
    for (const auto& c : present) list += (list.empty() ? "" : ", ") + c.path + " '" + c.label + "'";
    throw GpioError("gpio chip " + name + ": no chip with that name or label (" +
                    (list.empty() ? std::string("no /dev/gpiochip* present") : "present: " + list) + ")");
}

void check_line(const std::string& chip, unsigned chip_lines, int line, const char* role) {
    if (line >= 0 && static_cast<unsigned>(line) < chip_lines) return;
    throw GpioError("gpio chip " + chip + ": " + role + " line " + std::to_string(line) +
                    " does not exist (" +
                    (chip_lines == 0 ? std::string("the chip has no lines")
                                     : "the chip has lines 0.." + std::to_string(chip_lines - 1)) +
                    ")");
}

}  // namespace facecap::hal::internal::gpiod_seam
