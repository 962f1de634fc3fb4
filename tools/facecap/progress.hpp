// Progress of a long host command on stderr: frames done, rate and ETA, redrawn in place on a terminal, a plain
// line every 10 % (and at the end) otherwise, so logs and pipes stay readable.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace facecap::tools {

class Progress {
public:
    // `label` starts each line ("track"), `what` names the unit counted ("frames"). tty: stderr is a terminal.
    Progress(std::string label, std::string what, std::size_t total, bool tty);
    // One more unit done.
    void step();
    // The last line (a newline on a terminal). Also called by the destructor.
    void finish();
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    // "120/500 frames, 43.2 frames/s, ETA 9 s" for `done` units after `seconds`.
    static std::string line(std::size_t done, std::size_t total, double seconds, const std::string& what);
    // Whether stderr is a terminal; tty(): this progress redraws in place (a message first needs a newline).
    static bool stderr_is_tty();
    bool tty() const { return tty_; }

private:
    void print(bool final_line);

    std::string label_, what_;
    std::size_t total_, done_ = 0, next_plain_ = 0;
    bool tty_, finished_ = false;
    std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace facecap::tools
