// Session ids: YYYYMMDD-HHMMSS-<unit>-<nnnn>, unique, monotonic and sortable within a sessions folder.
#include "facecap/session/session_id.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <ctime>
#include <limits>
#include <system_error>

#include "facecap/session/types.hpp"

namespace facecap::session {

namespace {

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
    return a / b - ((a % b != 0) && ((a < 0) != (b < 0)));
}

bool all_digits(std::string_view s) {
    if (s.empty()) return false;
    for (char c : s)
        if (c < '0' || c > '9') return false;
    return true;
}

}  // namespace

bool valid_unit_name(const std::string& unit) {
    if (unit.empty() || unit.size() > 32) return false;
    for (char c : unit) {
        bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
        if (!ok) return false;
    }
    return true;
}

std::string make_session_id(std::int64_t realtime_ns, const std::string& unit, std::uint64_t number) {
    if (!valid_unit_name(unit))
        throw SessionError("session id: unit name '" + unit + "' must be 1-32 characters of A-Z a-z 0-9 _");
    std::time_t secs = static_cast<std::time_t>(floor_div(realtime_ns, 1'000'000'000));
    std::tm tm{};
    if (!gmtime_r(&secs, &tm)) throw SessionError("session id: realtime clock value out of range");
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04d%02d%02d-%02d%02d%02d-", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                  tm.tm_hour, tm.tm_min, tm.tm_sec);
    char num[32];
    std::snprintf(num, sizeof num, "%04llu", static_cast<unsigned long long>(number));
    return std::string(buf) + unit + "-" + num;
}

std::optional<SessionIdParts> parse_session_id(const std::string& id) {
    // date(8) '-' time(6) '-' unit '-' number(>=4); the unit has no '-'.
    std::string_view s = id;
    if (s.size() < 8 + 1 + 6 + 1 + 1 + 1 + 4) return std::nullopt;
    std::string_view date = s.substr(0, 8), time = s.substr(9, 6);
    if (s[8] != '-' || s[15] != '-' || !all_digits(date) || !all_digits(time)) return std::nullopt;
    std::string_view rest = s.substr(16);
    std::size_t dash = rest.rfind('-');
    if (dash == std::string_view::npos) return std::nullopt;
    std::string unit(rest.substr(0, dash));
    std::string_view number = rest.substr(dash + 1);
    if (!valid_unit_name(unit) || number.size() < 4 || number.size() > 19 || !all_digits(number))
        return std::nullopt;
    auto num = [](std::string_view d) {
        int v = 0;
        std::from_chars(d.data(), d.data() + d.size(), v);
        return v;
    };
    std::tm tm{};
    tm.tm_year = num(date.substr(0, 4)) - 1900;
    tm.tm_mon = num(date.substr(4, 2)) - 1;
    tm.tm_mday = num(date.substr(6, 2));
    tm.tm_hour = num(time.substr(0, 2));
    tm.tm_min = num(time.substr(2, 2));
    tm.tm_sec = num(time.substr(4, 2));
    if (tm.tm_mon < 0 || tm.tm_mon > 11 || tm.tm_mday < 1 || tm.tm_mday > 31 || tm.tm_hour > 23 ||
        tm.tm_min > 59 || tm.tm_sec > 60)
        return std::nullopt;
    SessionIdParts parts;
    parts.utc_seconds = static_cast<std::int64_t>(timegm(&tm));
    parts.unit = std::move(unit);
    std::from_chars(number.data(), number.data() + number.size(), parts.number);
    return parts;
}

std::string next_session_id(const std::filesystem::path& sessions_root, const std::string& unit,
                            std::int64_t realtime_ns) {
    std::uint64_t max_number = 0;
    std::int64_t newest_secs = std::numeric_limits<std::int64_t>::min();
    std::error_code ec;
    for (auto it = std::filesystem::directory_iterator(sessions_root, ec);
         !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
        auto parts = parse_session_id(it->path().filename().string());
        if (!parts) continue;
        max_number = std::max(max_number, parts->number);
        newest_secs = std::max(newest_secs, parts->utc_seconds);
    }
    std::int64_t secs = floor_div(realtime_ns, 1'000'000'000);
    if (secs < newest_secs) secs = newest_secs;  // the clock stepped back: keep ids sorted
    return make_session_id(secs * 1'000'000'000, unit, max_number + 1);
}

std::string format_utc(std::int64_t realtime_ns) {
    std::time_t secs = static_cast<std::time_t>(floor_div(realtime_ns, 1'000'000'000));
    auto ms = static_cast<int>((realtime_ns - static_cast<std::int64_t>(secs) * 1'000'000'000) / 1'000'000);
    std::tm tm{};
    if (!gmtime_r(&secs, &tm)) return "invalid-time";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                  tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
    return buf;
}

}  // namespace facecap::session
