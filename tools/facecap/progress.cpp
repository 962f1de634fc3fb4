// Progress lines of the host commands.
#include "progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace facecap::tools {

Progress::Progress(std::string label, std::string what, std::size_t total, bool tty)
    : label_(std::move(label)), what_(std::move(what)), total_(total), tty_(tty),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {
    next_plain_ = (total_ + 9) / 10;
}

Progress::~Progress() { finish(); }

bool Progress::stderr_is_tty() { return isatty(STDERR_FILENO) == 1; }

std::string Progress::line(std::size_t done, std::size_t total, double seconds, const std::string& what) {
    char buf[160];
    const double rate = seconds > 0 ? static_cast<double>(done) / seconds : 0.0;
    int n = std::snprintf(buf, sizeof buf, "%zu/%zu %s, %.1f %s/s", done, total, what.c_str(), rate, what.c_str());
    if (done < total && rate > 0) {
        const long eta = std::lround(static_cast<double>(total - done) / rate);
        if (eta >= 60)
            std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), ", ETA %ld min %02ld s", eta / 60, eta % 60);
        else
            std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), ", ETA %ld s", eta);
    }
    return buf;
}

void Progress::step() {
    ++done_;
    const auto now = std::chrono::steady_clock::now();
    if (tty_) {
        if (now - last_draw_ >= std::chrono::milliseconds(200) || done_ == total_) {
            last_draw_ = now;
            print(false);
        }
    } else if (done_ >= next_plain_ && done_ < total_) {
        next_plain_ += std::max<std::size_t>((total_ + 9) / 10, 1);
        print(false);
    }
}

void Progress::print(bool final_line) {
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::string text = label_ + ": " + line(done_, total_, secs, what_);
    if (tty_)
        std::fprintf(stderr, "\r\033[K%s%s", text.c_str(), final_line ? "\n" : "");
    else
        std::fprintf(stderr, "%s\n", text.c_str());
    std::fflush(stderr);
}

void Progress::finish() {
    if (finished_) return;
    finished_ = true;
    if (total_ > 0) print(true);
}

}  // namespace facecap::tools
