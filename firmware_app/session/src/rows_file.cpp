// frames.csv, the per-frame rows of a session: formatting and a reader that survives truncation and damage.
#include "facecap/session/rows_file.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>

namespace facecap::session {

namespace {

constexpr const char* kLeadColumns[] = {"seq", "stem", "state", "view",  "mono_ns", "real_ns",
                                        "rx",  "ry",   "rz",    "scale", "tx",      "ty"};
constexpr const char* kTailColumns[] = {"residual", "iterations", "latency_ms", "timecode", "tc_flag"};
constexpr std::size_t kLead = std::size(kLeadColumns);
constexpr std::size_t kTail = std::size(kTailColumns);
constexpr std::size_t kOldTail = 3;  // files from before timecodes end at latency_ms

std::size_t tail_of(bool timecode_columns) {
    return timecode_columns ? kTail : kOldTail;
}
constexpr std::size_t kMaxNotes = 8;

template <typename T>
void put_int(std::string& out, T v) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

template <typename T>
void put_real(std::string& out, T v) {
    if (std::isnan(v)) return;  // empty field
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void put_stem(std::string& out, std::string_view stem) {
    bool quote = stem.find_first_of(",\"") != std::string_view::npos;
    if (quote) out += '"';
    for (char c : stem) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
            out += '_';
        } else if (c == '"') {
            out += "\"\"";
        } else {
            out += c;
        }
    }
    if (quote) out += '"';
}

// Exact milliseconds with 6 decimals from integer nanoseconds.
void put_latency(std::string& out, std::int64_t ns) {
    if (ns < 0) {
        out += '-';
        ns = -ns;
    }
    put_int(out, ns / 1'000'000);
    out += '.';
    char frac[8];
    std::int64_t f = ns % 1'000'000;
    for (int i = 5; i >= 0; --i) {
        frac[i] = static_cast<char>('0' + f % 10);
        f /= 10;
    }
    out.append(frac, 6);
}

// Splits a CSV line into fields (RFC 4180 quoting). False on a malformed quote.
bool split_csv(std::string_view line, std::vector<std::string>& fields) {
    fields.clear();
    std::size_t i = 0;
    for (;;) {
        std::string field;
        if (i < line.size() && line[i] == '"') {
            ++i;
            for (;;) {
                if (i >= line.size()) return false;
                if (line[i] == '"') {
                    if (i + 1 < line.size() && line[i + 1] == '"') {
                        field += '"';
                        i += 2;
                        continue;
                    }
                    ++i;
                    break;
                }
                field += line[i++];
            }
            if (i < line.size() && line[i] != ',') return false;
        } else {
            std::size_t comma = line.find(',', i);
            std::size_t end = comma == std::string_view::npos ? line.size() : comma;
            field.assign(line.substr(i, end - i));
            if (field.find('"') != std::string::npos) return false;
            i = end;
        }
        fields.push_back(std::move(field));
        if (i >= line.size()) return true;
        ++i;  // past ','
    }
}

template <typename T>
bool parse_int(const std::string& s, T& v) {
    if (s.empty()) return false;
    auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// Empty -> NaN; otherwise the whole field must be a number.
template <typename T>
bool parse_real(const std::string& s, T& v) {
    if (s.empty()) {
        v = std::numeric_limits<T>::quiet_NaN();
        return true;
    }
    auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_latency(const std::string& s, std::int64_t& ns) {
    std::string_view v = s;
    bool neg = false;
    if (!v.empty() && v.front() == '-') {
        neg = true;
        v.remove_prefix(1);
    }
    std::size_t dot = v.find('.');
    if (dot == std::string_view::npos || dot == 0 || v.size() - dot - 1 != 6) return false;
    std::int64_t ms = 0, frac = 0;
    auto r1 = std::from_chars(v.data(), v.data() + dot, ms);
    if (r1.ec != std::errc() || r1.ptr != v.data() + dot || ms < 0) return false;
    auto r2 = std::from_chars(v.data() + dot + 1, v.data() + v.size(), frac);
    if (r2.ec != std::errc() || r2.ptr != v.data() + v.size() || frac < 0) return false;
    if (ms > std::numeric_limits<std::int64_t>::max() / 1'000'000 - 1) return false;
    ns = ms * 1'000'000 + frac;
    if (neg) ns = -ns;
    return true;
}

bool tail_matches(const std::vector<std::string>& f, std::size_t tail) {
    if (f.size() < kLead + tail) return false;
    for (std::size_t i = 0; i < tail; ++i)
        if (f[f.size() - tail + i] != kTailColumns[i]) return false;
    return true;
}

bool parse_header(std::string_view line, std::vector<std::string>& au_names, bool& timecode_columns) {
    std::vector<std::string> f;
    if (!split_csv(line, f) || f.size() < kLead + kOldTail) return false;
    for (std::size_t i = 0; i < kLead; ++i)
        if (f[i] != kLeadColumns[i]) return false;
    timecode_columns = tail_matches(f, kTail);
    if (!timecode_columns && !tail_matches(f, kOldTail)) return false;
    au_names.assign(f.begin() + kLead, f.end() - static_cast<std::ptrdiff_t>(tail_of(timecode_columns)));
    for (const auto& n : au_names)
        if (n.empty()) return false;
    return true;
}

// "HH:MM:SS:FF" or "HH:MM:SS;FF" (drop-frame), fields in range; empty: no timecode.
bool parse_timecode_field(const std::string& s, FrameRow& row) {
    row.has_timecode = !s.empty();
    row.timecode = {};
    if (s.empty()) return true;
    auto digits = [&](std::size_t at, unsigned max, std::uint8_t& v) {
        if (s[at] < '0' || s[at] > '9' || s[at + 1] < '0' || s[at + 1] > '9') return false;
        v = static_cast<std::uint8_t>((s[at] - '0') * 10 + (s[at + 1] - '0'));
        return v <= max;
    };
    Timecode& t = row.timecode;
    t.drop_frame = s.size() == 11 && s[8] == ';';
    return s.size() == 11 && s[2] == ':' && s[5] == ':' && (s[8] == ':' || s[8] == ';') &&
           digits(0, 23, t.hours) && digits(3, 59, t.minutes) && digits(6, 59, t.seconds) &&
           digits(9, 59, t.frames);
}

bool parse_timecode_flag(const std::string& s, FrameRow& row) {
    unsigned flag = 0;
    if (s.empty()) {
        row.tc_flag = TimecodeFlag::Ok;
        return !row.has_timecode;  // a timecode always has its flag
    }
    if (!parse_int(s, flag) || flag > 2 || !row.has_timecode) return false;
    row.tc_flag = static_cast<TimecodeFlag>(flag);
    return true;
}

bool parse_row(std::string_view line, std::size_t au_count, bool timecode_columns,
               std::vector<std::string>& f, FrameRow& row) {
    if (!split_csv(line, f) || f.size() != kLead + au_count + tail_of(timecode_columns)) return false;
    unsigned state = 0, view = 0, iterations = 0;
    if (!parse_int(f[0], row.seq)) return false;
    row.stem = f[1];
    if (!parse_int(f[2], state) || !frame_state_from(state, row.state)) return false;
    if (!parse_int(f[3], view) || view > 255) return false;
    row.view = static_cast<std::uint8_t>(view);
    if (!parse_int(f[4], row.mono_ns) || !parse_int(f[5], row.real_ns)) return false;
    double* pose[] = {&row.rx, &row.ry, &row.rz, &row.scale, &row.tx, &row.ty};
    for (std::size_t i = 0; i < 6; ++i)
        if (!parse_real(f[6 + i], *pose[i])) return false;
    row.au.resize(au_count);
    for (std::size_t i = 0; i < au_count; ++i)
        if (!parse_real(f[kLead + i], row.au[i])) return false;
    std::size_t t = kLead + au_count;
    if (!parse_real(f[t], row.residual)) return false;
    if (f[t + 1].empty()) {
        iterations = 0;
    } else if (!parse_int(f[t + 1], iterations) || iterations > 65535) {
        return false;
    }
    row.iterations = static_cast<std::uint16_t>(iterations);
    if (f[t + 2].empty()) {
        row.done_ns = 0;
    } else {
        std::int64_t lat = 0;
        if (!parse_latency(f[t + 2], lat)) return false;
        row.done_ns = row.mono_ns + lat;
    }
    if (!timecode_columns) {
        row.has_timecode = false;
        row.timecode = {};
        row.tc_flag = TimecodeFlag::Ok;
        return true;
    }
    return parse_timecode_field(f[t + 3], row) && parse_timecode_flag(f[t + 4], row);
}

// The columns of a file whose header was lost, from its first row that parses: the AU count (unless the
// caller gave the names) and whether the timecode columns are there (tried first: the current format).
bool learn_columns(std::string_view line, bool au_given, RowsScan& scan, std::vector<std::string>& fields,
                   FrameRow& row) {
    if (!split_csv(line, fields)) return false;
    const std::size_t size = fields.size();
    for (bool tc : {true, false}) {
        const std::size_t tail = tail_of(tc);
        if (size < kLead + tail) continue;
        const std::size_t n = au_given ? scan.au_names.size() : size - kLead - tail;
        if (!parse_row(line, n, tc, fields, row)) continue;
        if (!au_given) {
            scan.au_names.clear();
            for (std::size_t i = 0; i < n; ++i) scan.au_names.push_back("au" + std::to_string(i + 1));
        }
        scan.timecode_columns = tc;
        return true;
    }
    return false;
}

}  // namespace

std::string rows_header(const std::vector<std::string>& au_names) {
    std::string h;
    for (const char* c : kLeadColumns) {
        h += c;
        h += ',';
    }
    for (const auto& n : au_names) {
        h += n;
        h += ',';
    }
    h += "residual,iterations,latency_ms,timecode,tc_flag";
    return h;
}

void append_row(std::string& out, const FrameRow& row, std::size_t au_count) {
    const bool dropped = row.state == FrameState::Dropped || row.state == FrameState::NotTracked;
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    put_int(out, row.seq);
    out += ',';
    put_stem(out, row.stem);
    out += ',';
    put_int(out, static_cast<unsigned>(row.state));
    out += ',';
    put_int(out, static_cast<unsigned>(row.view));
    out += ',';
    put_int(out, row.mono_ns);
    out += ',';
    put_int(out, row.real_ns);
    for (double v : {row.rx, row.ry, row.rz, row.scale, row.tx, row.ty}) {
        out += ',';
        put_real(out, dropped ? nan : v);
    }
    for (std::size_t i = 0; i < au_count; ++i) {
        out += ',';
        if (!dropped && i < row.au.size()) put_real(out, row.au[i]);
    }
    out += ',';
    if (!dropped) put_real(out, row.residual);
    out += ',';
    if (!dropped) put_int(out, static_cast<unsigned>(row.iterations));
    out += ',';
    if (row.done_ns != 0) put_latency(out, row.done_ns - row.mono_ns);
    out += ',';
    if (row.has_timecode) {
        out += to_string(row.timecode);
        out += ',';
        put_int(out, static_cast<unsigned>(row.tc_flag));
    } else {
        out += ',';
    }
    out += '\n';
}

RowsScan scan_rows_file(const std::filesystem::path& file,
                        const std::function<void(const FrameRow&, std::string_view line)>& on_row,
                        const std::vector<std::string>* au_names_if_no_header) {
    RowsScan scan;
    bool columns_known = false;  // the header, or the fallback after a damaged one, gave the columns
    bool au_given = false;       // the header was damaged and the caller named the AU columns
    try {
        std::ifstream in(file, std::ios::binary);
        if (!in) {
            scan.notes.push_back(file.filename().string() + ": missing or unreadable");
            return scan;
        }
        scan.file_found = true;
        std::string line;
        std::vector<std::string> fields;
        FrameRow row;
        std::uint64_t offset = 0;
        std::uint64_t line_no = 0;
        auto note = [&](const std::string& what) {
            if (scan.notes.size() < kMaxNotes) scan.notes.push_back(what);
        };
        while (std::getline(in, line)) {
            ++line_no;
            const bool terminated = !in.eof();  // getline hit the newline, not the end of the file
            const std::uint64_t line_bytes = line.size() + (terminated ? 1 : 0);
            if (!terminated) {
                scan.tail_bytes = line.size();
                scan.bytes_dropped += line.size();
                note(file.filename().string() + ": dropped the cut-off last line " + std::to_string(line_no) +
                     " (" + std::to_string(line.size()) + " bytes without newline)");
                break;
            }
            if (line_no == 1) {
                if (parse_header(line, scan.au_names, scan.timecode_columns)) {
                    scan.header_ok = columns_known = true;
                    scan.valid_end = offset + line_bytes;
                } else {
                    // Only the header is lost: the rows after it stay valid (docs/sessions.md), their AU
                    // columns given by the caller (the manifest's au_names) or by the first row that parses.
                    ++scan.lines_dropped;
                    scan.bytes_dropped += line_bytes;
                    note(file.filename().string() + ": line 1: not a frames.csv header");
                    if (au_names_if_no_header) {
                        scan.au_names = *au_names_if_no_header;
                        au_given = true;
                    }
                }
                offset += line_bytes;
                continue;
            }
            if (!columns_known) columns_known = learn_columns(line, au_given, scan, fields, row);
            if (columns_known && parse_row(line, scan.au_names.size(), scan.timecode_columns, fields, row)) {
                if (scan.valid_end < offset) scan.damage_before_end = true;
                ++scan.rows;
                scan.valid_end = offset + line_bytes;
                if (on_row) on_row(row, line);
            } else {
                ++scan.lines_dropped;
                scan.bytes_dropped += line_bytes;
                note(file.filename().string() + ": dropped damaged line " + std::to_string(line_no) +
                     " at byte " + std::to_string(offset));
            }
            offset += line_bytes;
        }
        if (in.bad()) note(file.filename().string() + ": read error");
    } catch (const std::exception& e) {
        scan.notes.push_back(file.filename().string() + ": " + e.what());
    }
    return scan;
}

std::vector<FrameRow> read_rows_file(const std::filesystem::path& file, RowsScan* scan) {
    std::vector<FrameRow> rows;
    RowsScan s = scan_rows_file(file, [&](const FrameRow& r, std::string_view) { rows.push_back(r); });
    if (scan) *scan = std::move(s);
    return rows;
}

}  // namespace facecap::session
