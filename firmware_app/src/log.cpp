#include "log.hpp"

#include <cstdio>
#include <mutex>

namespace facecap::daemon {

void log_line(const std::string& line) {
    static std::mutex mu;
    std::lock_guard lock(mu);
    std::fprintf(stderr, "facecapd: %s\n", line.c_str());
    std::fflush(stderr);
}

}  // namespace facecap::daemon
