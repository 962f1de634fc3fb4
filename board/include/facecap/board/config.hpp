// Board files: one YAML per board (yaml-cpp, read as PyYAML reads it), every key checked against one table.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "facecap/board/expand.hpp"

namespace facecap::board {

// A bad board file or override. what() is "<file>:<line>: <key>: <problem>" (line, key or file may be
// absent).
class BoardError : public std::runtime_error {
  public:
    BoardError(const std::string& file, const std::string& key, const std::string& problem)
        : BoardError(file, 0, key, problem) {}
    BoardError(const std::string& file, int line, const std::string& key, const std::string& problem)
        : std::runtime_error(format(file, line, key, problem)),
          file_(file),
          key_(key),
          problem_(problem),
          line_(line) {}
    const std::string& file() const { return file_; }
    const std::string& key() const { return key_; }
    const std::string& problem() const { return problem_; }
    int line() const { return line_; }  // 1-based; 0 when not known (defaults, --set)

  private:
    static std::string format(const std::string& f, int line, const std::string& k, const std::string& p) {
        std::string s;  // appended piece by piece (GCC 12's -Wrestrict misfires on ":" + std::string&&)
        if (!f.empty()) {
            s.append(f);
            if (line > 0) s.append(":").append(std::to_string(line));
            s.append(": ");
        }
        if (!k.empty()) s.append(k).append(": ");
        return s.append(p);
    }
    std::string file_, key_, problem_;
    int line_ = 0;
};

enum class KeyType {
    string,   // free text (${VAR} expanded)
    path,     // a file or directory (${VAR} expanded; relative paths are relative to the board file)
    choice,   // one of `choices`
    integer,  // whole number in [min, max] (or one of `choices` when given)
    number,   // real number in [min, max]
    boolean,  // true/false, yes/no, on/off, 1/0
    numbers,  // list of real numbers, list_min..list_max long
    strings,  // list of text
};
std::string_view key_type_name(KeyType t);

struct KeySpec {
    std::string_view key;
    KeyType type = KeyType::string;
    std::string_view default_value;  // text form (used when has_default)
    bool has_default = false;
    bool required = false;  // always required (conditional requirements are in BoardConfig::validate)
    double min = 0;
    double max = 0;
    std::vector<std::string_view> choices;
    std::size_t list_min = 0;
    std::size_t list_max = 0;
    std::string_view help;
};

// The single table of known board keys (docs/hal.md lists it).
const std::vector<KeySpec>& board_keys();
const KeySpec* find_board_key(std::string_view key);

using BoardValue =
    std::variant<std::string, std::int64_t, double, bool, std::vector<double>, std::vector<std::string>>;

class BoardConfig {
  public:
    // Defaults only, not validated (tests and tools fill it with set()).
    BoardConfig();
    explicit BoardConfig(std::filesystem::path file);

    const std::filesystem::path& file() const { return file_; }
    // Whether the key has a value (from the file, an override or its default).
    bool has(std::string_view key) const;
    // Typed reads; throw BoardError naming the key when it is unknown, unset or of another type.
    const std::string& text(std::string_view key) const;  // string, path and choice keys
    std::int64_t integer(std::string_view key) const;
    double number(std::string_view key) const;  // number keys (and integer keys)
    bool boolean(std::string_view key) const;
    const std::vector<double>& numbers(std::string_view key) const;
    const std::vector<std::string>& strings(std::string_view key) const;
    // text() or `fallback` when unset.
    std::string text_or(std::string_view key, const std::string& fallback) const;

    // Parses `value` as the key's type (lists as "[1, 2]" or "1,2"), expands ${VAR} through `lookup`,
    // checks range/choices and sets it. Throws BoardError naming the key and what is allowed.
    void set(std::string_view key, std::string_view value,
             const VariableLookup& lookup = environment_lookup());
    // Sets a value that has already been parsed and checked (the loader uses it).
    void set_value(std::string_view key, BoardValue value);
    // Cross-key rules: backend-specific required keys, distinct GPIO lines, lines on the chip,
    // enabled transports need their host, calibration complete when enabled. Throws BoardError.
    void validate() const;
    // Every key that has a value, in table order, with its text form (for manifests and --dump).
    std::vector<std::pair<std::string, std::string>> entries() const;

  private:
    const KeySpec& spec(std::string_view key) const;
    const BoardValue& value(std::string_view key) const;
    std::filesystem::path file_;
    std::map<std::string, BoardValue, std::less<>> values_;
};

// Reads a board file, applies "key=value" overrides (as from --set) and validates. ${VAR} in values is
// expanded through `lookup`. Throws BoardError naming the file, the key and the problem.
BoardConfig load_board(const std::filesystem::path& file, const std::vector<std::string>& overrides = {},
                       const VariableLookup& lookup = environment_lookup());

// The directory holding the board files shipped with facecap (rpi4.yaml, rpi5.yaml, cm4.yaml, host-sim.yaml).
std::filesystem::path board_files_dir();

}  // namespace facecap::board
