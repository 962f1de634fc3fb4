// SMPTE timecode: labels (drop-frame included) and the stamper over 10-minute virtual-time runs.
#include "facecap/timecode.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace facecap {
namespace {

const char* const kRates[] = {"24", "25", "30", "50", "60", "29.97", "59.94"};

TimecodeRate rate(const char* name) {
    auto r = parse_timecode_rate(name);
    EXPECT_TRUE(r.has_value()) << name;
    return *r;
}

TEST(Timecode, RatesParseAndUnknownOnesAreRefusedNamingTheValue) {
    EXPECT_EQ(rate("25"), (TimecodeRate{25, 1, false}));
    EXPECT_EQ(rate("29.97"), (TimecodeRate{30000, 1001, true}));
    EXPECT_EQ(rate("59.94"), (TimecodeRate{60000, 1001, true}));
    for (const char* name : kRates) EXPECT_EQ(to_string(rate(name)), name);
    const auto bad = parse_timecode_rate("23.976");
    ASSERT_FALSE(bad.has_value());
    EXPECT_NE(bad.error().find("'23.976'"), std::string::npos) << bad.error();
}

TEST(Timecode, LabelsPerDay) {
    EXPECT_EQ(rate("24").labels_per_day(), 24u * 86400u);
    EXPECT_EQ(rate("60").labels_per_day(), 60u * 86400u);
    // Drop-frame: 2 (4) labels skipped in 9 of every 10 minutes.
    EXPECT_EQ(rate("29.97").labels_per_day(), 30u * 86400u - 2u * 9u * 144u);
    EXPECT_EQ(rate("59.94").labels_per_day(), 60u * 86400u - 4u * 9u * 144u);
}

TEST(Timecode, DropFrameSkipsTheFirstLabelsOfEachMinuteNotDivisibleByTen) {
    const TimecodeRate df = rate("29.97");
    EXPECT_EQ(to_string(timecode_from_label(1799, df)), "00:00:59;29");
    EXPECT_EQ(to_string(timecode_from_label(1800, df)), "00:01:00;02");
    EXPECT_EQ(to_string(timecode_from_label(17981, df)), "00:09:59;29");
    EXPECT_EQ(to_string(timecode_from_label(17982, df)), "00:10:00;00");
    EXPECT_EQ(to_string(timecode_from_label(17982 + 1800, df)), "00:11:00;02");
    const TimecodeRate df60 = rate("59.94");
    EXPECT_EQ(to_string(timecode_from_label(3599, df60)), "00:00:59;59");
    EXPECT_EQ(to_string(timecode_from_label(3600, df60)), "00:01:00;04");
    EXPECT_FALSE(timecode_label(Timecode{0, 1, 0, 1, true}, df).has_value());
    EXPECT_TRUE(timecode_label(Timecode{0, 10, 0, 0, true}, df).has_value());
}

// Every label of a day maps to a distinct timecode and back, in order, at every rate.
TEST(Timecode, EveryLabelOfADayRoundTripsInOrder) {
    for (const char* name : kRates) {
        const TimecodeRate r = rate(name);
        Timecode prev{};
        for (std::uint32_t label = 0; label < r.labels_per_day(); ++label) {
            const Timecode tc = timecode_from_label(label, r);
            const auto back = timecode_label(tc, r);
            ASSERT_TRUE(back.has_value()) << name << " label " << label << ": " << back.error();
            ASSERT_EQ(*back, label) << name;
            if (label > 0) {
                const auto key = [](const Timecode& t) {
                    return ((t.hours * 60 + t.minutes) * 60 + t.seconds) * 100 + t.frames;
                };
                ASSERT_LT(key(prev), key(tc)) << name << " label " << label;
            }
            prev = tc;
        }
        EXPECT_EQ(to_string(prev),
                  std::string("23:59:59") + (r.drop_frame ? ";" : ":") + std::to_string(r.label_fps() - 1));
    }
}

TEST(Timecode, TextRoundTripsAndMalformedTextIsRefused) {
    const TimecodeRate df = rate("29.97");
    const auto tc = parse_timecode("01:23:45;12", df);
    ASSERT_TRUE(tc.has_value()) << tc.error();
    EXPECT_EQ(to_string(*tc), "01:23:45;12");
    EXPECT_FALSE(parse_timecode("01:23:45:12", df).has_value());  // non-drop separator at a drop-frame rate
    EXPECT_FALSE(parse_timecode("01:01:00;01", df).has_value());  // a label drop-frame skips
    EXPECT_FALSE(parse_timecode("24:00:00:00", rate("25")).has_value());
    EXPECT_FALSE(parse_timecode("00:00:00:25", rate("25")).has_value());
    EXPECT_FALSE(parse_timecode("0:00:00:00", rate("25")).has_value());
}

// A camera's capture stamps: frame k at start + k * period * (1 / speed), plus a deterministic jitter of up
// to `jitter` of a period either way.
struct Camera {
    TimecodeRate rate;
    std::int64_t start_ns;
    double speed = 1.0;  // 1.001: 0.1 % fast
    double jitter = 0.0;
    std::uint32_t lcg = 12345;

    std::int64_t stamp(std::uint64_t k) {
        const long double period = 1e9L * rate.den / rate.num / speed;
        lcg = lcg * 1664525u + 1013904223u;
        const double u = (lcg >> 8) / double(1u << 24) * 2.0 - 1.0;  // [-1, 1)
        return start_ns + static_cast<std::int64_t>(period * k + period * jitter * u);
    }
};

struct RunCounts {
    std::uint64_t frames = 0, ok = 0, repeated = 0, skipped = 0, bad_steps = 0;
};

// Ten minutes of frames through a stamper. Ok frames must advance the label by exactly the frame_seq step.
RunCounts run_ten_minutes(Camera cam, std::uint64_t seq_step = 1) {
    TimecodeStamper stamper(cam.rate);
    RunCounts c;
    const std::uint64_t frames = static_cast<std::uint64_t>(600.0 * cam.rate.num / cam.rate.den * cam.speed);
    TimecodeStamp prev;
    for (std::uint64_t k = 0; k < frames; k += seq_step) {
        const TimecodeStamp s = stamper.stamp(k, cam.stamp(k));
        EXPECT_EQ(timecode_from_label(s.label, cam.rate), s.tc);
        if (c.frames > 0) {
            const std::uint32_t step =
                (s.label + cam.rate.labels_per_day() - prev.label) % cam.rate.labels_per_day();
            if (s.flag == TimecodeFlag::Ok && step != seq_step) ++c.bad_steps;
            if (s.flag == TimecodeFlag::Repeated && step >= seq_step) ++c.bad_steps;
            if (s.flag == TimecodeFlag::Skipped && step <= seq_step) ++c.bad_steps;
        }
        ++c.frames;
        c.ok += s.flag == TimecodeFlag::Ok;
        c.repeated += s.flag == TimecodeFlag::Repeated;
        c.skipped += s.flag == TimecodeFlag::Skipped;
        prev = s;
    }
    return c;
}

constexpr std::int64_t kNoon = 1'781'870'400'000'000'000;  // 2026-06-19 12:00:00 UTC

std::int64_t phase_ns(const TimecodeRate& r, double phase) {
    return static_cast<std::int64_t>(phase * 1e9 * r.den / r.num);
}

TEST(TimecodeStamper, AtTheNominalRateEveryFrameAdvancesByOneAtEveryRate) {
    for (const char* name : kRates) {
        const TimecodeRate r = rate(name);
        for (double phase : {0.02, 0.5, 0.98}) {
            const RunCounts c = run_ten_minutes(Camera{r, kNoon + phase_ns(r, phase), 1.0, 0.02});
            EXPECT_EQ(c.ok, c.frames) << name << " phase " << phase;
            EXPECT_EQ(c.bad_steps, 0u) << name << " phase " << phase;
            EXPECT_GE(c.frames, 600u * r.label_fps() - 600u) << name;
        }
    }
}

TEST(TimecodeStamper, ACameraPointOnePercentFastHasItsRepeatsFlaggedAndCounted) {
    for (const char* name : kRates) {
        const TimecodeRate r = rate(name);
        const RunCounts c = run_ten_minutes(Camera{r, kNoon + phase_ns(r, 0.5), 1.001, 0.02});
        // 0.1 % more frames than periods: one repeat per 1000 frames.
        const double expected = 600.0 * r.num / r.den * 0.001;
        EXPECT_NEAR(static_cast<double>(c.repeated), expected, 1.0) << name;
        EXPECT_EQ(c.skipped, 0u) << name;
        EXPECT_EQ(c.bad_steps, 0u) << name;
    }
}

TEST(TimecodeStamper, ACameraPointOnePercentSlowHasItsSkipsFlagged) {
    for (const char* name : kRates) {
        const TimecodeRate r = rate(name);
        const RunCounts c = run_ten_minutes(Camera{r, kNoon + phase_ns(r, 0.5), 0.999, 0.02});
        const double expected = 600.0 * r.num / r.den * 0.999 * (1 / 0.999 - 1);
        EXPECT_NEAR(static_cast<double>(c.skipped), expected, 1.0) << name;
        EXPECT_EQ(c.repeated, 0u) << name;
        EXPECT_EQ(c.bad_steps, 0u) << name;
    }
}

TEST(TimecodeStamper, FramesTheCameraLostAdvanceTheLabelByTheirSequenceStep) {
    const RunCounts c = run_ten_minutes(Camera{rate("25"), kNoon + 7'000'000, 1.0, 0.02}, 3);
    EXPECT_EQ(c.ok, c.frames);
    EXPECT_EQ(c.bad_steps, 0u);
}

TEST(TimecodeStamper, TheTimecodeIsTimeOfDayAndTwoSyncedUnitsAgree) {
    const TimecodeRate r = rate("25");
    TimecodeStamper a(r), b(r), local(r, 3600LL * 1'000'000'000);
    // Unit b captures 11 ms after unit a, in the same 40 ms periods.
    for (std::uint64_t k = 0; k < 100; ++k) {
        const std::int64_t t = kNoon + 5'000'000 + static_cast<std::int64_t>(k) * 40'000'000;
        const TimecodeStamp sa = a.stamp(k, t), sb = b.stamp(k, t + 11'000'000);
        ASSERT_EQ(sa.tc, sb.tc) << k;
        if (k == 0) {
            EXPECT_EQ(to_string(sa.tc), "12:00:00:00");
            EXPECT_EQ(to_string(local.stamp(k, t).tc), "13:00:00:00");
        }
        if (k == 26) {
            EXPECT_EQ(to_string(sa.tc), "12:00:01:01");
        }
    }
}

// At midnight the timecode wraps to zero. A drop-frame day has about 2.6 frame periods more than labels:
// the last ones repeat 23:59:59;29 and are flagged, not hidden.
TEST(TimecodeStamper, MidnightWrapsToZeroAndDropFrameFlagsTheDaysExtraPeriods) {
    for (const char* name : {"25", "29.97"}) {
        const TimecodeRate r = rate(name);
        TimecodeStamper s(r);
        const std::int64_t midnight = kNoon + 12LL * 3600 * 1'000'000'000;
        const long double period = 1e9L * r.den / r.num;
        std::vector<std::string> seen;
        std::vector<TimecodeFlag> flags;
        for (std::uint64_t k = 0; k < 10; ++k) {
            const auto t = midnight - static_cast<std::int64_t>(period * 5) +
                           static_cast<std::int64_t>(period * k + period / 2);
            const TimecodeStamp st = s.stamp(k, t);
            seen.push_back(to_string(st.tc));
            flags.push_back(st.flag);
        }
        // The wrap: the first period starting at or after midnight (at 29.97 midnight falls inside a period).
        const auto zero = std::find(seen.begin(), seen.end(), r.drop_frame ? "00:00:00;00" : "00:00:00:00");
        ASSERT_NE(zero, seen.end()) << name;
        const std::size_t z = static_cast<std::size_t>(zero - seen.begin());
        EXPECT_EQ(seen[z - 1], r.drop_frame ? "23:59:59;29" : "23:59:59:24") << name;
        if (!r.drop_frame) {
            EXPECT_EQ(z, 5u);
        }
        int repeats = 0;
        for (std::size_t k = 1; k < seen.size(); ++k) {
            repeats += flags[k] == TimecodeFlag::Repeated;
            if (k >= z || !r.drop_frame) {
                EXPECT_EQ(flags[k], TimecodeFlag::Ok) << name << " " << k << " " << seen[k];
            }
        }
        // 86400 s hold 2589410.6 periods of 1001/30000 s and 2589408 labels: 2 or 3 periods are extra.
        if (r.drop_frame) {
            EXPECT_GE(repeats, 2) << name;
            EXPECT_LE(repeats, 3) << name;
        } else {
            EXPECT_EQ(repeats, 0) << name;
        }
    }
}

}  // namespace
}  // namespace facecap
