// Shared helpers of the downstream tests: deterministic packets, the documented example, canonical text.
#pragma once

#include <bit>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "facecap/downstream/packet.hpp"

namespace facecap::test {

using downstream::ParamPacket;

// A packet whose every field depends on `seq`, so a mix-up of packets or fields shows.
inline ParamPacket make_packet(std::uint64_t seq, std::uint32_t session = 4242, std::uint16_t unit = 3) {
    ParamPacket p;
    p.unit_id = unit;
    p.session_id = session;
    p.frame_seq = seq;
    p.mono_ns = static_cast<std::int64_t>(1'000'000'000ULL + seq * 40'000'000ULL);  // wraps for huge seq
    p.real_ns = static_cast<std::int64_t>(1'717'171'717'000'000'000ULL + seq * 40'000'123ULL);
    p.state = static_cast<downstream::FrameState>(seq % 4);
    p.view_id = static_cast<std::uint8_t>(seq % 3);
    const float s = static_cast<float>(seq);
    p.rx = -10.0f + 0.25f * s;
    p.ry = 3.5f - 0.125f * s;
    p.rz = 0.0625f * s;
    p.scale = 150.0f + s / 7.0f;
    p.tx = 320.5f + s / 3.0f;
    p.ty = 240.25f - s / 9.0f;
    p.au_count = static_cast<std::uint8_t>(6 + seq % 11);  // 6..16
    for (std::size_t i = 0; i < p.au_count; ++i)
        p.au[i] = 0.01f * static_cast<float>(i + 1) * (seq % 2 ? -s : s);
    p.residual = 0.001f * s;
    p.iterations = static_cast<std::uint16_t>(1 + seq % 20);
    return p;
}

// The example packet of docs/protocol.md section 2.2.
inline ParamPacket docs_example_packet() {
    ParamPacket p;
    p.unit_id = 3;
    p.session_id = 74565;
    p.frame_seq = 1500;
    p.mono_ns = 123456789012345LL;
    p.real_ns = 1717171717123456789LL;
    p.state = downstream::FrameState::Tracking;
    p.view_id = 1;
    p.rx = -4.5f;
    p.ry = 12.25f;
    p.rz = 1.5f;
    p.scale = 152.5f;
    p.tx = 320.25f;
    p.ty = 241.5f;
    p.au_count = 6;
    const float aus[6] = {0.125f, -0.25f, 0.5f, 0.0625f, -0.375f, 0.75f};
    for (int i = 0; i < 6; ++i) p.au[i] = aus[i];
    p.residual = 0.03125f;
    p.iterations = 7;
    return p;
}

// The same text tests/firmware_app/doc_decoder.py prints for a decoded packet (floats as float32 bits).
inline std::string canonical(const ParamPacket& p) {
    static const char* const kStates[] = {"tracking", "lost", "recovering", "dropped"};
    auto bits = [](float f) {
        char b[16];
        std::snprintf(b, sizeof b, "%08x", std::bit_cast<std::uint32_t>(f));
        return std::string(b);
    };
    std::ostringstream out;
    out << "seq=" << p.frame_seq << " unit=" << p.unit_id << " session=" << p.session_id
        << " mono=" << p.mono_ns << " real=" << p.real_ns
        << " state=" << kStates[static_cast<int>(p.state) % 4] << " view=" << int{p.view_id}
        << " pose=" << bits(p.rx) << ',' << bits(p.ry) << ',' << bits(p.rz) << ',' << bits(p.scale) << ','
        << bits(p.tx) << ',' << bits(p.ty) << " aus=";
    for (std::size_t i = 0; i < p.au_count; ++i) out << (i ? "," : "") << bits(p.au[i]);
    out << " residual=" << bits(p.residual) << " iter=" << p.iterations;
    return out.str();
}

inline std::vector<std::uint8_t> from_hex(const std::string& hex) {
    std::vector<std::uint8_t> bytes;
    for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
        bytes.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
    return bytes;
}

inline std::string to_hex(const std::vector<std::uint8_t>& bytes) {
    std::string hex;
    char b[4];
    for (const auto x : bytes) {
        std::snprintf(b, sizeof b, "%02x", x);
        hex += b;
    }
    return hex;
}

inline std::string read_text_file(const std::string& path) {
    std::ifstream in(path);
    std::stringstream all;
    all << in.rdbuf();
    return all.str();
}

// The hex dump of docs/protocol.md between <!-- example-packet:begin --> and <!-- example-packet:end -->,
// "offset: bytes" lines; empty if the markers are missing.
inline std::vector<std::uint8_t> docs_example_bytes(const std::string& docs_text) {
    const auto begin = docs_text.find("<!-- example-packet:begin -->");
    const auto end = docs_text.find("<!-- example-packet:end -->");
    if (begin == std::string::npos || end == std::string::npos || end < begin) return {};
    std::istringstream lines(docs_text.substr(begin, end - begin));
    std::string line, hex;
    while (std::getline(lines, line)) {
        const auto colon = line.find(':');
        if (colon != 4) continue;  // "0000: 46 43 ..."
        for (char c : line.substr(colon + 1))
            if (std::isxdigit(static_cast<unsigned char>(c))) hex += c;
    }
    return from_hex(hex);
}

}  // namespace facecap::test
