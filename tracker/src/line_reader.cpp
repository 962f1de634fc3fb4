// Line-oriented tokenizer shared by the WFM and GSA readers.
#include "facecap/tracker/internal/line_reader.hpp"

#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <type_traits>

namespace facecap::tracker::internal {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

std::string printable(std::string_view s) {
    std::string out;
    for (char c : s.substr(0, 40)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
    if (s.size() > 40) out += "...";
    return out;
}

}  // namespace

LineReader::LineReader(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {}

std::optional<TextLine> LineReader::next_data() {
    comments_.clear();
    while (pos_ < text_.size()) {
        std::size_t end = text_.find('\n', pos_);
        if (end == std::string_view::npos) end = text_.size();
        std::string_view raw = text_.substr(pos_, end - pos_);
        pos_ = end + 1;
        ++line_no_;
        std::string_view line = trim(raw);
        if (line.empty()) continue;
        if (line.front() == '#') {
            comments_.emplace_back(trim(line.substr(1)));
            all_comments_.push_back(comments_.back());
            continue;
        }
        if (line.find('\0') != std::string_view::npos) fail(line_no_, "NUL byte in a data line");
        TextLine out;
        out.number = line_no_;
        std::size_t i = 0;
        while (i < line.size()) {
            while (i < line.size() && is_space(line[i])) ++i;
            std::size_t j = i;
            while (j < line.size() && !is_space(line[j])) ++j;
            if (j > i) out.fields.push_back(line.substr(i, j - i));
            i = j;
        }
        return out;
    }
    return std::nullopt;
}

bool LineReader::saw_comment(std::string_view text) const {
    for (const auto& c : all_comments_)
        if (c == text) return true;
    return false;
}

TextLine LineReader::expect_line(const std::string& what) {
    auto line = next_data();
    if (!line) fail(0, "unexpected end of file (truncated?) while reading " + what);
    return *line;
}

void LineReader::expect_fields(const TextLine& line, std::size_t n, const std::string& what) const {
    if (line.fields.size() != n)
        fail(line.number, what + ": expected " + std::to_string(n) + " field" + (n == 1 ? "" : "s") + ", found " +
                              std::to_string(line.fields.size()));
}

int LineReader::parse_int(const TextLine& line, std::size_t field, const std::string& what) const {
    std::string_view s = line.fields.at(field);
    int value = 0;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc() || ptr != s.data() + s.size())
        fail(line.number, what + ": '" + printable(s) + "' is not an integer");
    return value;
}

namespace {
// strtod/strtof with the whole token consumed; `range` names the failure when the value is not finite or
// out of the type's range.
template <typename T>
T parse_real(const LineReader& r, const TextLine& line, std::size_t field, const std::string& what,
             const char* range) {
    const std::string token(line.fields.at(field));
    char* end = nullptr;
    errno = 0;
    T value;
    if constexpr (std::is_same_v<T, float>)
        value = std::strtof(token.c_str(), &end);
    else
        value = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size() || token.empty())
        r.fail(line.number, what + ": '" + printable(token) + "' is not a number");
    if (!std::isfinite(value) || errno == ERANGE)
        r.fail(line.number, what + ": '" + printable(token) + "' " + range);
    return value;
}
}  // namespace

double LineReader::parse_double(const TextLine& line, std::size_t field, const std::string& what) const {
    return parse_real<double>(*this, line, field, what, "is not a finite number");
}

float LineReader::parse_float(const TextLine& line, std::size_t field, const std::string& what) const {
    return parse_real<float>(*this, line, field, what, "is out of float range");
}

int LineReader::expect_count(const std::string& what, int max_value) {
    TextLine line = expect_line(what);
    expect_fields(line, 1, what);
    int n = parse_int(line, 0, what);
    if (n < 0 || n > max_value)
        fail(line.number, what + ": " + std::to_string(n) + " is outside 0.." + std::to_string(max_value));
    return n;
}

void LineReader::fail(int line, const std::string& problem) const { throw InputError(file_, line, problem); }

}  // namespace facecap::tracker::internal
