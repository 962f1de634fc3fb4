// Helpers for the session recorder tests: scratch folders, deterministic frame rows, file utilities.
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "facecap/session/rows_file.hpp"
#include "facecap/session/types.hpp"

namespace facecap::test {

// A fresh folder under the system temp dir, removed at the end of the test.
class ScratchDir {
  public:
    explicit ScratchDir(const std::string& tag) {
        static int counter = 0;
        path_ = std::filesystem::temp_directory_path() /
                ("facecap_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
        std::filesystem::remove_all(path_);
        std::filesystem::create_directories(path_);
    }
    ~ScratchDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::filesystem::path& path() const { return path_; }

  private:
    std::filesystem::path path_;
};

inline std::vector<std::string> test_au_names() {
    return {"AU10", "AU20", "AU23_24", "AU41"};
}

inline session::SessionInfo test_info() {
    session::SessionInfo info;
    info.unit = "hmc01";
    info.board = "host-sim";
    info.model = "models/franck.fcm";
    info.camera = {{"width", "640"}, {"height", "480"}, {"fps", "30"}, {"exposure", "auto: \"fast\""}};
    info.take = {"kitchen, night", "7", "Ana \"the voice\" Lima"};
    info.au_names = test_au_names();
    info.start_real_ns = 1'717'236'000'000'000'000LL;  // 2024-06-01T10:00:00Z
    info.start_mono_ns = 5'000'000'000LL;
    return info;
}

// Frame `seq` of a synthetic take at 30 fps: every field depends on seq, with awkward stems and states.
inline session::FrameRow test_row(std::uint64_t seq, std::size_t au_count = 4) {
    session::FrameRow r;
    r.seq = seq;
    r.mono_ns = 5'000'000'000LL + static_cast<std::int64_t>(seq) * 33'333'333LL;
    r.real_ns = 1'717'236'000'000'000'000LL + static_cast<std::int64_t>(seq) * 33'333'333LL;
    r.stem = seq % 7 == 3   ? "take,\"odd\"_" + std::to_string(seq)
             : seq % 5 == 0 ? ""
                            : "franck_" + std::to_string(seq);
    r.state = static_cast<session::FrameState>(seq % 11 == 4 ? 3 : seq % 13 == 6 ? 1 : seq % 17 == 9 ? 2 : 0);
    r.view = static_cast<std::uint8_t>(seq % 3);
    r.rx = std::sin(0.1 * static_cast<double>(seq)) * 20.0;
    r.ry = -1.0 / 3.0 + static_cast<double>(seq);
    r.rz = 1e-7 * static_cast<double>(seq);
    r.scale = 412.5 + static_cast<double>(seq % 9);
    r.tx = 320.25 - static_cast<double>(seq) / 7.0;
    r.ty = 240.0;
    for (std::size_t i = 0; i < au_count; ++i)
        r.au.push_back(static_cast<float>(std::cos(static_cast<double>(seq + i))) * 0.7f);
    r.residual = 0.01f * static_cast<float>(seq % 100);
    r.iterations = static_cast<std::uint16_t>(seq % 20);
    // Latency 8..40 ms in 1 us steps; some frames never reached a transport.
    r.done_ns =
        seq % 19 == 0 ? 0 : r.mono_ns + 8'000'000 + static_cast<std::int64_t>((seq * 7919) % 32'000) * 1000;
    // A timecode on most rows (drop-frame on some), every flag; none on a few (a file from before them).
    r.has_timecode = seq % 23 != 5;
    if (r.has_timecode) {
        r.timecode = {static_cast<std::uint8_t>(seq % 24), static_cast<std::uint8_t>(seq * 7 % 60),
                      static_cast<std::uint8_t>(seq * 13 % 60), static_cast<std::uint8_t>(seq % 30),
                      seq % 4 == 1};
        r.tc_flag = static_cast<facecap::TimecodeFlag>(seq % 3);
    }
    return r;
}

// The text a row produces in frames.csv (compares rows including NaN fields).
inline std::string row_text(const session::FrameRow& r, std::size_t au_count = 4) {
    std::string s;
    session::append_row(s, r, au_count);
    return s;
}

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

inline void spit(const std::filesystem::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << text;
}

inline std::size_t count_char(const std::string& s, char c) {
    std::size_t n = 0;
    for (char x : s) n += x == c;
    return n;
}

inline void copy_tree(const std::filesystem::path& from, const std::filesystem::path& to) {
    std::filesystem::remove_all(to);
    std::filesystem::copy(from, to, std::filesystem::copy_options::recursive);
}

}  // namespace facecap::test
