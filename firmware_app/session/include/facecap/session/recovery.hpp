// Start-up recovery: closes every unclosed session as recovered, whatever state its files are in.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/session/types.hpp"

namespace facecap::session {

struct RecoveredSession {
    std::string session_id;
    std::filesystem::path dir;
    Summary summary;  // recomputed from the surviving rows; status "recovered"
    std::uint64_t rows_kept = 0;
    std::uint64_t lines_dropped = 0;  // damaged complete lines removed from frames.csv
    std::uint64_t bytes_dropped = 0;  // bytes removed from frames.csv (damaged lines and a cut-off tail)
    bool manifest_damaged = false;   // the open manifest was missing or cut short; rebuilt from what was left
    std::vector<std::string> notes;  // what was dropped or repaired (also written to events.log)
    bool ok = true;  // false: the repaired files could not all be written (retried next start)
};

// Recovers one session folder, unless its manifest is complete and says closed or recovered
// (then returns false and leaves it alone). Never throws.
bool recover_session_dir(const std::filesystem::path& dir, RecoveredSession& out) noexcept;

// Recovers every session folder under sessions_root (a missing root is no error), in name order; `log`
// receives one line per repaired session and per problem. Never throws.
std::vector<RecoveredSession> recover_sessions(
    const std::filesystem::path& sessions_root,
    const std::function<void(std::string_view line)>& log = {}) noexcept;

}  // namespace facecap::session
