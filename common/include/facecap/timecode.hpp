// SMPTE timecode for facecap's frames: rates, labels (drop-frame included) and the stamper that gives each
// captured frame its timecode from its realtime capture stamp (docs/daemon.md, "Timecode").
//
// A frame's timecode is time of day: the number of whole frame periods of the nominal rate since midnight
// (UTC plus a configured offset) at the frame's CLOCK_REALTIME capture stamp. Two units whose clocks are
// synchronised therefore give the same timecode to frames captured in the same frame period.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "facecap/expected.hpp"

namespace facecap {

// A nominal frame rate num/den frames per second. Drop-frame labelling is defined for 30000/1001 and
// 60000/1001 only (SMPTE ST 12-1: labels 00 and 01, or 00-03, skipped at each minute not divisible by 10).
struct TimecodeRate {
    std::uint32_t num = 25;
    std::uint32_t den = 1;
    bool drop_frame = false;

    // Frames per second as labelled: 30 for 29.97, 60 for 59.94.
    constexpr std::uint32_t label_fps() const { return (num + den - 1) / den; }
    // Labels skipped at the start of each minute not divisible by 10 (0 unless drop-frame).
    constexpr std::uint32_t dropped_per_minute() const { return drop_frame ? label_fps() / 15 : 0; }
    // Distinct labels in one day: 00:00:00:00 up to 23:59:59:(fps-1), less the dropped ones.
    constexpr std::uint32_t labels_per_day() const {
        return 24u * 3600u * label_fps() - 24u * 6u * 9u * dropped_per_minute();
    }
    bool operator==(const TimecodeRate&) const = default;
};

// The rates facecap supports: "24", "25", "30", "50", "60", and with drop-frame "29.97", "59.94".
inline Expected<TimecodeRate> parse_timecode_rate(std::string_view s) {
    if (s == "24") return TimecodeRate{24, 1, false};
    if (s == "25") return TimecodeRate{25, 1, false};
    if (s == "30") return TimecodeRate{30, 1, false};
    if (s == "50") return TimecodeRate{50, 1, false};
    if (s == "60") return TimecodeRate{60, 1, false};
    if (s == "29.97") return TimecodeRate{30000, 1001, true};
    if (s == "59.94") return TimecodeRate{60000, 1001, true};
    return Unexpected{"timecode rate '" + std::string(s) +
                      "' is not one of 24, 25, 30, 50, 60, 29.97, 59.94"};
}

inline std::string to_string(const TimecodeRate& r) {
    if (r.den == 1) return std::to_string(r.num);
    return r.num == 30000   ? "29.97"
           : r.num == 60000 ? "59.94"
                            : std::to_string(r.num) + "/" + std::to_string(r.den);
}

struct Timecode {
    std::uint8_t hours = 0, minutes = 0, seconds = 0, frames = 0;
    bool drop_frame = false;
    bool operator==(const Timecode&) const = default;
};

// The timecode of label `label` (frames since 00:00:00:00, below labels_per_day()).
constexpr Timecode timecode_from_label(std::uint32_t label, const TimecodeRate& r) {
    const std::uint32_t fps = r.label_fps(), drop = r.dropped_per_minute();
    std::uint32_t n = label % r.labels_per_day();
    if (drop != 0) {
        const std::uint32_t per_10min = 600 * fps - 9 * drop, per_min = 60 * fps - drop;
        const std::uint32_t d = n / per_10min, m = n % per_10min;
        n += 9 * drop * d + (m > drop ? drop * ((m - drop) / per_min) : 0);
    }
    Timecode tc;
    tc.frames = static_cast<std::uint8_t>(n % fps);
    tc.seconds = static_cast<std::uint8_t>(n / fps % 60);
    tc.minutes = static_cast<std::uint8_t>(n / (fps * 60) % 60);
    tc.hours = static_cast<std::uint8_t>(n / (fps * 3600) % 24);
    tc.drop_frame = r.drop_frame;
    return tc;
}

// The label of `tc` at rate `r`; nothing when tc is not a valid label of that rate (a field out of range,
// or a label that drop-frame skips).
inline Expected<std::uint32_t> timecode_label(const Timecode& tc, const TimecodeRate& r) {
    const std::uint32_t fps = r.label_fps(), drop = r.dropped_per_minute();
    if (tc.hours > 23 || tc.minutes > 59 || tc.seconds > 59 || tc.frames >= fps)
        return Unexpected{"timecode field out of range for rate " + to_string(r)};
    if (drop != 0 && tc.minutes % 10 != 0 && tc.seconds == 0 && tc.frames < drop)
        return Unexpected{"timecode label skipped by drop-frame at rate " + to_string(r)};
    const std::uint32_t total_minutes = tc.hours * 60u + tc.minutes;
    const std::uint32_t nominal = (total_minutes * 60u + tc.seconds) * fps + tc.frames;
    return nominal - drop * (total_minutes - total_minutes / 10);
}

// "HH:MM:SS:FF", with ';' before the frames for drop-frame (SMPTE's written convention).
inline std::string to_string(const Timecode& tc) {
    char s[12] = {};
    const auto two = [&](int at, unsigned v) {
        s[at] = static_cast<char>('0' + v / 10 % 10);
        s[at + 1] = static_cast<char>('0' + v % 10);
    };
    two(0, tc.hours), two(3, tc.minutes), two(6, tc.seconds), two(9, tc.frames);
    s[2] = s[5] = ':';
    s[8] = tc.drop_frame ? ';' : ':';
    return std::string(s, 11);
}

// Reads "HH:MM:SS:FF" or "HH:MM:SS;FF" (the separator before FF must match the rate's drop-frame) and
// checks it against the rate.
inline Expected<Timecode> parse_timecode(std::string_view s, const TimecodeRate& r) {
    const auto digit = [&](std::size_t i) { return i < s.size() && s[i] >= '0' && s[i] <= '9'; };
    const char sep = r.drop_frame ? ';' : ':';
    const bool shape = s.size() == 11 && s[2] == ':' && s[5] == ':' && s[8] == sep && digit(0) && digit(1) &&
                       digit(3) && digit(4) && digit(6) && digit(7) && digit(9) && digit(10);
    if (!shape) return Unexpected{"timecode '" + std::string(s) + "' is not HH:MM:SS" + sep + "FF"};
    const auto two = [&](std::size_t at) {
        return static_cast<std::uint8_t>((s[at] - '0') * 10 + (s[at + 1] - '0'));
    };
    const Timecode tc{two(0), two(3), two(6), two(9), r.drop_frame};
    if (auto label = timecode_label(tc, r); !label)
        return Unexpected{"timecode '" + std::string(s) + "': " + label.error()};
    return tc;
}

// How a frame's timecode follows the previous frame's, judged against the camera's sequence step: a
// camera at its nominal rate advances the timecode by exactly the frame_seq step (1, or more across
// frames the camera itself lost). Repeated: fewer (the camera runs fast); Skipped: more (it runs slow).
enum class TimecodeFlag : std::uint8_t { Ok = 0, Repeated = 1, Skipped = 2 };

inline const char* to_string(TimecodeFlag f) {
    return f == TimecodeFlag::Ok ? "ok" : f == TimecodeFlag::Repeated ? "repeated" : "skipped";
}

struct TimecodeStamp {
    Timecode tc;
    std::uint32_t label = 0;  // frames since 00:00:00:00 (timecode_from_label(label) == tc)
    TimecodeFlag flag = TimecodeFlag::Ok;
};

// Gives each frame of a take its timecode. A capture stamp within a quarter of a frame period of a period
// boundary is sensor or clock jitter, not drift: such a stamp keeps the sequence's step instead of being
// flagged. Anything further off is flagged, so drift is never hidden.
class TimecodeStamper {
  public:
    explicit TimecodeStamper(TimecodeRate rate, std::int64_t utc_offset_ns = 0)
        : rate_(rate), offset_ns_(utc_offset_ns) {}

    const TimecodeRate& rate() const { return rate_; }

    TimecodeStamp stamp(std::uint64_t frame_seq, std::int64_t real_ns) {
        const __int128 t = static_cast<__int128>(real_ns) + offset_ns_;
        const __int128 period_units =
            static_cast<__int128>(rate_.den) * 1'000'000'000;  // one period, in t*num
        const __int128 scaled = t * rate_.num;
        std::int64_t count = static_cast<std::int64_t>(floor_div(scaled, period_units));
        const __int128 phase = scaled - static_cast<__int128>(count) * period_units;  // [0, period_units)
        TimecodeFlag flag = TimecodeFlag::Ok;
        if (have_prev_) {
            const std::int64_t expected = prev_count_ + static_cast<std::int64_t>(frame_seq - prev_seq_);
            if (count == expected + 1 && phase * 4 < period_units) {
                count = expected;
            } else if (count == expected - 1 && phase * 4 > 3 * period_units) {
                count = expected;
            } else if (count != expected) {
                flag = count < expected ? TimecodeFlag::Repeated : TimecodeFlag::Skipped;
            }
        }
        const std::uint32_t label = label_of_count(count);
        if (have_prev_ && flag == TimecodeFlag::Ok) {
            // The labels themselves must step as the sequence does (mod a day): a drop-frame day has more
            // periods than labels, so its last periods repeat 23:59:59;29 and are flagged here.
            const std::uint64_t day = rate_.labels_per_day();
            const std::uint64_t step = (label + day - prev_label_) % day,
                                want = (frame_seq - prev_seq_) % day;
            if (step != want) flag = step < want ? TimecodeFlag::Repeated : TimecodeFlag::Skipped;
        }
        have_prev_ = true;
        prev_seq_ = frame_seq;
        prev_count_ = count;
        prev_label_ = label;
        return {timecode_from_label(label, rate_), label, flag};
    }

  private:
    static __int128 floor_div(__int128 a, __int128 b) {
        __int128 q = a / b;
        if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
        return q;
    }
    // Periods counted from the epoch -> label within the period's day (its start's day, offset applied). A
    // drop-frame day holds about 2.6 (5.2) periods more than its labels: those keep the day's last label.
    std::uint32_t label_of_count(std::int64_t count) const {
        constexpr __int128 day_ns = static_cast<__int128>(86400) * 1'000'000'000;
        const __int128 period_units = static_cast<__int128>(rate_.den) * 1'000'000'000;
        const __int128 start_scaled = static_cast<__int128>(count) * period_units;  // = start_ns * num
        const __int128 day = floor_div(start_scaled, day_ns * rate_.num);
        // First period starting at or after the day's midnight: ceil(day * day_ns * num / period_units).
        const __int128 first = -floor_div(-(day * day_ns * rate_.num), period_units);
        const __int128 index = count - first, last = rate_.labels_per_day() - 1;
        return static_cast<std::uint32_t>(index < last ? index : last);
    }

    TimecodeRate rate_;
    std::int64_t offset_ns_ = 0;
    bool have_prev_ = false;
    std::uint64_t prev_seq_ = 0;
    std::int64_t prev_count_ = 0;
    std::uint32_t prev_label_ = 0;
};

}  // namespace facecap
