// What the recorder and recovery share: file names, event and transport lines, counters from rows.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/latency.hpp"
#include "facecap/session/types.hpp"

namespace facecap::session::internal {

inline constexpr const char* kManifestFile = "manifest.yaml";
inline constexpr const char* kRowsFile = "frames.csv";
inline constexpr const char* kEventsFile = "events.log";
inline constexpr const char* kTransportsFile = "transports.csv";
inline constexpr const char* kSummaryFile = "summary.json";
inline constexpr const char* kReserveFile = "reserve";
inline constexpr const char* kTransportsHeader = "mono_ns,transport,sent,lost";

// "<utc> <mono_ns> <text>\n" with newlines and control characters in text escaped.
std::string event_line(std::int64_t real_ns, std::int64_t mono_ns, std::string_view text);

// "<mono_ns>,<name>,<sent>,<lost>\n"; ',' and control characters in the name become '_'.
std::string transport_line(std::int64_t mono_ns, std::string_view name, const TransportCounters& c);

// Last counters per transport from transports.csv; damaged or cut-off lines are skipped (noted).
std::map<std::string, TransportCounters> read_transports(const std::filesystem::path& file,
                                                         std::vector<std::string>& notes);

// Counters and latency over a sequence of rows.
struct RowTally {
    std::uint64_t rows = 0, tracked = 0, lost = 0, recovering = 0, dropped = 0, not_tracked = 0;
    std::uint64_t timecode_rows = 0, timecode_repeated = 0, timecode_skipped = 0;
    std::uint64_t first_seq = 0, last_seq = 0;
    std::int64_t first_mono = 0, last_mono = 0, first_real = 0, last_real = 0;
    LatencyStats latency;
    void add(const FrameRow& row);
    // Fills the frame counters, fps and latency fields of a summary.
    void fill(Summary& s) const;
    // The manifest's `frames` map: first and last sequence numbers and capture times.
    YamlNode frames_map() const;
};

// The counters, transports, latency and error of a summary as manifest sections.
void put_summary_in_manifest(YamlNode& manifest, const Summary& s);

}  // namespace facecap::session::internal
