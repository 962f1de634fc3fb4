// Helpers for the facecapd process tests: board files, sequence subsets, summary.json and CSV reading, ports.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace facecap::test {

// A TCP port on 127.0.0.1 that was free a moment ago.
inline int free_tcp_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
}

// The numeric value of "key": N in a summary.json; nullopt when absent, NaN for null.
inline std::optional<double> json_number(const std::string& json, const std::string& key) {
    const std::string k = "\"" + key + "\": ";
    const auto at = json.find(k);
    if (at == std::string::npos) return std::nullopt;
    const std::string rest = json.substr(at + k.size(), 40);
    if (rest.rfind("null", 0) == 0) return std::numeric_limits<double>::quiet_NaN();
    return std::strtod(rest.c_str(), nullptr);
}

// json_number that must be there: a test failure naming the key when it is absent (-1 then).
inline double required_number(const std::string& json, const std::string& key) {
    const auto v = json_number(json, key);
    EXPECT_TRUE(v.has_value()) << "no " << key << " in " << json;
    return v.value_or(-1);
}

// "key": "text" in a summary.json or a manifest line `key: "text"` (first match).
inline std::optional<std::string> quoted_value(const std::string& text, const std::string& key_prefix) {
    const auto at = text.find(key_prefix);
    if (at == std::string::npos) return std::nullopt;
    const auto q = text.find('"', at + key_prefix.size());
    if (q == std::string::npos) return std::nullopt;
    const auto e = text.find('"', q + 1);
    return text.substr(q + 1, e - q - 1);
}

// The quoted value of the first YAML line whose key is `key` ("actor:"), at any indent: unlike quoted_value,
// "actor:" does not match inside "lost_factor:".
inline std::optional<std::string> yaml_quoted_value(const std::string& text, const std::string& key) {
    for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
        std::size_t b = at;
        while (b > 0 && text[b - 1] == ' ') --b;
        if (b == 0 || text[b - 1] == '\n') return quoted_value(text.substr(at), key);
    }
    return std::nullopt;
}

// A CSV file with a header as rows of column -> text (no quoting needed for the tests' files).
inline std::vector<std::map<std::string, std::string>> read_csv(const std::filesystem::path& file) {
    std::ifstream f(file);
    std::string line;
    std::vector<std::string> header;
    std::vector<std::map<std::string, std::string>> rows;
    auto split = [](const std::string& l) {
        std::vector<std::string> out;
        std::string cell;
        std::istringstream in(l);
        while (std::getline(in, cell, ',')) out.push_back(cell);
        if (!l.empty() && l.back() == ',') out.emplace_back();
        return out;
    };
    if (!std::getline(f, line)) return rows;
    header = split(line);
    while (std::getline(f, line)) {
        const auto cells = split(line);
        std::map<std::string, std::string> row;
        for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
        rows.push_back(std::move(row));
    }
    return rows;
}

// A sequence folder (images/ + points/) of symlinks to frames start, start+step, ... < stop of `source`.
inline void make_sequence_subset(const std::filesystem::path& source, const std::filesystem::path& out,
                                 int start, int stop, int step) {
    namespace fs = std::filesystem;
    fs::create_directories(out / "images");
    fs::create_directories(out / "points");
    for (int i = start; i < stop; i += step) {
        char stem[32];
        std::snprintf(stem, sizeof stem, "franck_%05d", i);
        fs::create_symlink(source / "images" / (std::string(stem) + ".jpg"),
                           out / "images" / (std::string(stem) + ".jpg"));
        fs::create_symlink(source / "points" / (std::string(stem) + ".pts"),
                           out / "points" / (std::string(stem) + ".pts"));
    }
}

// The session folders under a sessions root, sorted.
inline std::vector<std::filesystem::path> session_dirs(const std::filesystem::path& root) {
    std::vector<std::filesystem::path> dirs;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(root, ec))
        if (e.is_directory()) dirs.push_back(e.path());
    std::sort(dirs.begin(), dirs.end());
    return dirs;
}

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

}  // namespace facecap::test
