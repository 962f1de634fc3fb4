// What the recorder and recovery share: file names, event and transport lines, counters from rows.
#include "facecap/session/internal/session_files.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

#include "facecap/session/session_id.hpp"

namespace facecap::session::internal {

std::string event_line(std::int64_t real_ns, std::int64_t mono_ns, std::string_view text) {
    std::string line = format_utc(real_ns);
    line += ' ';
    line += std::to_string(mono_ns);
    line += ' ';
    for (char c : text) {
        if (c == '\n') {
            line += "\\n";
        } else if (c == '\\') {
            line += "\\\\";
        } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
            line += '?';
        } else {
            line += c;
        }
    }
    line += '\n';
    return line;
}

std::string transport_line(std::int64_t mono_ns, std::string_view name, const TransportCounters& c) {
    std::string line = std::to_string(mono_ns);
    line += ',';
    for (char ch : name) line += (ch == ',' || ch == '"' || static_cast<unsigned char>(ch) < 0x20) ? '_' : ch;
    line += ',';
    line += std::to_string(c.sent);
    line += ',';
    line += std::to_string(c.lost);
    line += '\n';
    return line;
}

std::map<std::string, TransportCounters> read_transports(const std::filesystem::path& file,
                                                         std::vector<std::string>& notes) {
    std::map<std::string, TransportCounters> result;
    std::ifstream in(file, std::ios::binary);
    if (!in) return result;  // absent: no transport counters were ever recorded
    std::string line;
    std::uint64_t line_no = 0, damaged = 0;
    auto parse_u64 = [](std::string_view s, std::uint64_t& v) {
        auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
    };
    while (std::getline(in, line)) {
        ++line_no;
        if (in.eof()) {  // no newline: cut off
            notes.push_back(file.filename().string() + ": dropped the cut-off last line " +
                            std::to_string(line_no));
            break;
        }
        if (line_no == 1 && line == kTransportsHeader) continue;
        std::string_view v = line;
        std::size_t c1 = v.find(','), c2 = v.find(',', c1 + 1), c3 = v.find(',', c2 + 1);
        bool ok = c1 != std::string_view::npos && c2 != std::string_view::npos &&
                  c3 != std::string_view::npos && v.find(',', c3 + 1) == std::string_view::npos &&
                  c2 > c1 + 1;
        std::int64_t mono = 0;
        TransportCounters tc;
        if (ok) {
            auto r = std::from_chars(v.data(), v.data() + c1, mono);
            ok = r.ec == std::errc() && r.ptr == v.data() + c1 &&
                 parse_u64(v.substr(c2 + 1, c3 - c2 - 1), tc.sent) && parse_u64(v.substr(c3 + 1), tc.lost);
        }
        if (!ok) {
            ++damaged;
            continue;
        }
        result[std::string(v.substr(c1 + 1, c2 - c1 - 1))] = tc;
    }
    if (damaged)
        notes.push_back(file.filename().string() + ": skipped " + std::to_string(damaged) + " damaged lines");
    return result;
}

void RowTally::add(const FrameRow& row) {
    if (rows == 0) {
        first_seq = row.seq;
        first_mono = row.mono_ns;
        first_real = row.real_ns;
    }
    ++rows;
    last_seq = row.seq;
    last_mono = row.mono_ns;
    last_real = row.real_ns;
    switch (row.state) {
        case FrameState::Tracking:
            ++tracked;
            break;
        case FrameState::Lost:
            ++lost;
            break;
        case FrameState::Recovering:
            ++recovering;
            break;
        case FrameState::Dropped:
            ++dropped;
            break;
        case FrameState::NotTracked:
            ++not_tracked;
            break;
    }
    if (row.done_ns != 0) latency.add_ns(row.done_ns - row.mono_ns);
    if (row.has_timecode) {
        ++timecode_rows;
        timecode_repeated += row.tc_flag == TimecodeFlag::Repeated;
        timecode_skipped += row.tc_flag == TimecodeFlag::Skipped;
    }
}

YamlNode RowTally::frames_map() const {
    YamlNode frames = YamlNode::new_map();
    frames.set("first_seq", YamlNode::uinteger(first_seq));
    frames.set("last_seq", YamlNode::uinteger(last_seq));
    frames.set("first_mono_ns", YamlNode::integer(first_mono));
    frames.set("last_mono_ns", YamlNode::integer(last_mono));
    frames.set("last_realtime_ns", YamlNode::integer(last_real));
    return frames;
}

void RowTally::fill(Summary& s) const {
    s.frames_captured = rows;
    s.frames_tracked = tracked;
    s.frames_lost = lost;
    s.frames_recovering = recovering;
    s.frames_dropped = dropped;
    s.frames_not_tracked = not_tracked;
    s.timecode_rows = timecode_rows;
    s.timecode_repeated = timecode_repeated;
    s.timecode_skipped = timecode_skipped;
    s.fps = 0;
    if (rows >= 2 && last_mono > first_mono)
        s.fps = static_cast<double>(rows - 1) / (static_cast<double>(last_mono - first_mono) / 1e9);
    s.latency_samples = latency.count();
    s.latency_ms_p50 = latency.p50_ms();
    s.latency_ms_p99 = latency.p99_ms();
}

void put_summary_in_manifest(YamlNode& manifest, const Summary& s) {
    YamlNode counters = YamlNode::new_map();
    counters.set("frames_captured", YamlNode::uinteger(s.frames_captured));
    counters.set("frames_tracked", YamlNode::uinteger(s.frames_tracked));
    counters.set("frames_lost", YamlNode::uinteger(s.frames_lost));
    counters.set("frames_recovering", YamlNode::uinteger(s.frames_recovering));
    counters.set("frames_dropped", YamlNode::uinteger(s.frames_dropped));
    if (s.frames_not_tracked) counters.set("frames_not_tracked", YamlNode::uinteger(s.frames_not_tracked));
    if (s.timecode_rows) {
        counters.set("timecode_repeated", YamlNode::uinteger(s.timecode_repeated));
        counters.set("timecode_skipped", YamlNode::uinteger(s.timecode_skipped));
    }
    counters.set("fps", YamlNode::real(s.fps));
    counters.set("latency_samples", YamlNode::uinteger(s.latency_samples));
    counters.set("latency_ms_p50", YamlNode::real(s.latency_ms_p50));
    counters.set("latency_ms_p99", YamlNode::real(s.latency_ms_p99));
    manifest.set("counters", std::move(counters));
    YamlNode transports = YamlNode::new_map();
    for (const auto& [name, c] : s.transports) {
        YamlNode t = YamlNode::new_map();
        t.set("sent", YamlNode::uinteger(c.sent));
        t.set("lost", YamlNode::uinteger(c.lost));
        transports.set(name, std::move(t));
    }
    manifest.set("transports", std::move(transports));
    if (!s.error.empty()) {
        manifest.set("error", YamlNode::str(s.error));
    } else {
        manifest.erase("error");
    }
}

}  // namespace facecap::session::internal
