#include "log.hpp"

#include <cstdio>
#include <mutex>

#include "controller.hpp"

namespace facecap::daemon {

void log_line(const std::string& line) {
    static std::mutex mu;
    std::lock_guard lock(mu);
    std::fprintf(stderr, "facecapd: %s\n", printable_log_line(line).c_str());
    std::fflush(stderr);
}

}  // namespace facecap::daemon
