// Line-oriented tokenizer for the WFM and GSA text formats: skips '#' comments, keeps line numbers.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/tracker/error.hpp"

namespace facecap::tracker::internal {

struct TextLine {
    int number = 0;                        // 1-based line number in the file
    std::vector<std::string_view> fields;  // whitespace-separated fields
};

class LineReader {
public:
    LineReader(std::string_view text, std::string file);

    // Next line holding data (non-blank, not a comment); nullopt at end of input.
    std::optional<TextLine> next_data();
    // Comment lines (text after '#', trimmed) seen between the previous data line and the last one returned.
    const std::vector<std::string>& comments_before() const { return comments_; }
    // Whether a comment line with exactly this text (after '#', trimmed) was seen anywhere so far.
    bool saw_comment(std::string_view text) const;

    // Reads one data line, failing with `what` in the message at end of input.
    TextLine expect_line(const std::string& what);
    int expect_count(const std::string& what, int max_value);
    double parse_double(const TextLine& line, std::size_t field, const std::string& what) const;
    float parse_float(const TextLine& line, std::size_t field, const std::string& what) const;
    int parse_int(const TextLine& line, std::size_t field, const std::string& what) const;
    void expect_fields(const TextLine& line, std::size_t n, const std::string& what) const;

    [[noreturn]] void fail(int line, const std::string& problem) const;
    const std::string& file() const { return file_; }

private:
    std::string_view text_;
    std::string file_;
    std::size_t pos_ = 0;
    int line_no_ = 0;
    std::vector<std::string> comments_;
    std::vector<std::string> all_comments_;
};

}  // namespace facecap::tracker::internal
