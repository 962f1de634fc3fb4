// The realtime clock's synchronisation state when a take starts (docs/daemon.md, "Timecode"): chrony's own
// report when chronyd runs, else the kernel's NTP state (adjtimex(2), which a PTP daemon such as phc2sys or
// any NTP client sets), else unknown.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace facecap::daemon {

struct ClockSync {
    std::string state = "unknown";  // "synchronised", "unsynchronised" or "unknown"
    std::string source = "none";    // "chrony", "kernel" (adjtimex) or "none"
    std::string detail;             // for a person: stratum, offset, error bounds, or why unknown
};

// Asks chronyc (only when chronyd's socket exists, so a unit without chrony never waits for it), then the
// kernel. Takes a few milliseconds with chrony; call it off the tracking thread.
ClockSync probe_clock_sync();

// chronyc -c tracking's CSV line as a ClockSync (source "chrony"); state unknown when it does not parse.
ClockSync clock_sync_from_chrony(const std::string& csv_line);

// The manifest's `clock` map: the state, its source and detail.
std::vector<std::pair<std::string, std::string>> clock_section(const ClockSync& sync);

}  // namespace facecap::daemon
