// Test helpers: data locations.
#include "test_data.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace facecap::test {

std::filesystem::path data_dir() {
    if (const char* v = std::getenv("FACECAP_DATA"); v && *v) return v;
    return FACECAP_DATA_DEFAULT;
}

std::filesystem::path eval_dir() {
    if (const char* v = std::getenv("FACECAP_DATA"); v && *v) return std::filesystem::path(v) / ".." / "eval";
    return FACECAP_EVAL_DEFAULT;
}

std::filesystem::path source_dir() { return FACECAP_SOURCE_DIR; }

bool data_required() {
    const char* v = std::getenv("FACECAP_REQUIRE_DATA");
    return v && std::string(v) == "1";
}

std::string read_file(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    if (!f) throw std::runtime_error("cannot open " + p.string());
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace facecap::test
