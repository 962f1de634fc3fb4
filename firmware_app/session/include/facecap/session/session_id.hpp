// Session ids: YYYYMMDD-HHMMSS-<unit>-<nnnn>, unique, monotonic and sortable within a sessions folder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace facecap::session {

struct SessionIdParts {
    std::int64_t utc_seconds = 0;  // seconds since the epoch, UTC
    std::string unit;
    std::uint64_t number = 0;
};

// True for a usable unit name: 1..32 characters of [A-Za-z0-9_].
bool valid_unit_name(const std::string& unit);

// Formats an id from a realtime clock reading (UTC), unit name and counter (>= 1, zero-padded to 4 digits).
// Throws SessionError for an invalid unit name.
std::string make_session_id(std::int64_t realtime_ns, const std::string& unit, std::uint64_t number);

// Parses an id made by make_session_id; nullopt for any other name.
std::optional<SessionIdParts> parse_session_id(const std::string& id);

// The next id in `sessions_root` for `unit`: number = 1 + the largest number of any session there (any
// unit), time = the realtime clock, but never earlier than the newest existing id's time, so ids sort in
// creation order even when the clock steps back (a board without RTC). Missing folder: number 1.
std::string next_session_id(const std::filesystem::path& sessions_root, const std::string& unit,
                            std::int64_t realtime_ns);

// ISO 8601 UTC with milliseconds, e.g. 2024-03-01T12:00:00.123Z.
std::string format_utc(std::int64_t realtime_ns);

}  // namespace facecap::session
