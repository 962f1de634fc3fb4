// The clock's synchronisation state: chronyc -c tracking, else adjtimex(2).
#include "clock_sync.hpp"

#include <sys/timex.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace facecap::daemon {

namespace {

constexpr const char* kChronyc = "/usr/bin/chronyc";
constexpr const char* kChronySocket = "/run/chrony/chronyd.sock";

ClockSync from_kernel() {
    ClockSync s;
    s.source = "kernel";
    timex tx{};
    const int rc = ::adjtimex(&tx);
    if (rc == -1) {
        s.source = "none";
        s.detail = std::string("adjtimex: ") + std::strerror(errno) + "; chronyd not running";
        return s;
    }
    const bool unsync = rc == TIME_ERROR || (tx.status & STA_UNSYNC) != 0;
    s.state = unsync ? "unsynchronised" : "synchronised";
    s.detail = "adjtimex: " + std::string(unsync ? "STA_UNSYNC" : "synchronised") + ", maxerror " +
               std::to_string(tx.maxerror) + " us, esterror " + std::to_string(tx.esterror) + " us";
    return s;
}

}  // namespace

ClockSync clock_sync_from_chrony(const std::string& csv_line) {
    // RefID,name,stratum,ref time,system offset,last offset,RMS offset,frequency,residual frequency,skew,
    // root delay,root dispersion,update interval,leap status
    std::vector<std::string> f;
    std::stringstream in(csv_line);
    for (std::string field; std::getline(in, field, ',');) f.push_back(field);
    ClockSync s;
    s.source = "chrony";
    if (f.size() < 14) {
        s.detail = "chronyc -c tracking: unexpected answer '" + csv_line.substr(0, 80) + "'";
        return s;
    }
    const std::string& leap = f[13];
    s.state = leap == "Not synchronised" ? "unsynchronised" : "synchronised";
    s.detail = "chrony: " + leap + ", reference " + f[1] + ", stratum " + f[2] + ", offset " + f[4] +
               " s, root dispersion " + f[11] + " s";
    return s;
}

ClockSync probe_clock_sync() {
    if (::access(kChronyc, X_OK) == 0 && ::access(kChronySocket, F_OK) == 0) {
        if (std::FILE* p = ::popen("/usr/bin/chronyc -c tracking 2>/dev/null", "r")) {
            char line[512] = {};
            const bool got = std::fgets(line, sizeof line, p) != nullptr;
            ::pclose(p);
            std::string text = got ? line : "";
            while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
            if (got) return clock_sync_from_chrony(text);
        }
    }
    return from_kernel();
}

std::vector<std::pair<std::string, std::string>> clock_section(const ClockSync& sync) {
    return {{"sync", sync.state}, {"source", sync.source}, {"detail", sync.detail}};
}

}  // namespace facecap::daemon
