// frames.csv, the per-frame rows of a session: format and a reader that survives truncation and damage.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/session/types.hpp"

namespace facecap::session {

// Header line (without newline): seq,stem,state,view,mono_ns,real_ns,rx,ry,rz,scale,tx,ty,<au>,residual,
// iterations,latency_ms,timecode,tc_flag. (Files from before timecodes end at latency_ms; they still read.)
std::string rows_header(const std::vector<std::string>& au_names);

// Appends one row and its newline. Doubles and floats are written in shortest round-trip form, latency
// (done_ns - mono_ns) exactly in ms with 6 decimals; a dropped row (state 3) leaves parameters, residual
// and iterations empty, and so does a NaN value; done_ns == 0 leaves latency empty. The stem is quoted
// when it holds ',' or '"'; control characters in it become '_'. Missing AU values are left empty.
void append_row(std::string& out, const FrameRow& row, std::size_t au_count);

struct RowsScan {
    bool file_found = false;
    bool header_ok = false;
    std::vector<std::string> au_names;
    bool timecode_columns = false;    // the file has the timecode and tc_flag columns
    std::uint64_t rows = 0;           // valid rows
    std::uint64_t lines_dropped = 0;  // complete lines that did not parse (damage)
    std::uint64_t bytes_dropped = 0;  // bytes of dropped lines plus an unterminated tail
    std::uint64_t valid_end = 0;      // file offset just after the last valid row (or the header)
    bool damage_before_end = false;  // a dropped line lies before valid_end (truncation alone cannot do that)
    std::uint64_t tail_bytes = 0;    // bytes after the last newline (a cut-off row)
    std::vector<std::string> notes;  // what was dropped and where (first few)
};

// Reads frames.csv, calling on_row for each valid row with its text (without newline). A row counts only
// when its newline is there and every field parses; other lines are dropped and counted. A damaged header
// line loses only itself: the rows are read with the AU columns of `au_names_if_no_header` when given, else
// with the column count of the first line that parses as a row (names au1, au2, ...). Never throws.
RowsScan scan_rows_file(const std::filesystem::path& file,
                        const std::function<void(const FrameRow&, std::string_view line)>& on_row,
                        const std::vector<std::string>* au_names_if_no_header = nullptr);

// All valid rows of a rows file (values written empty come back as NaN; done_ns = mono_ns + latency).
std::vector<FrameRow> read_rows_file(const std::filesystem::path& file, RowsScan* scan = nullptr);

}  // namespace facecap::session
