// The takes on a unit: list them (state, frames, size, fetched), mark one fetched by the host, and prune
// the oldest fetched takes to keep disk space free (docs/daemon.md, "Takes off the unit").
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "facecap/expected.hpp"

namespace facecap::session {

// The file in a take's folder that says the host has a copy (its text: the UTC time of the mark).
inline constexpr const char* kFetchedFile = "fetched";

struct TakeListing {
    std::string id;                 // the folder name (the session id)
    std::filesystem::path dir;
    std::string status;             // open, closed, recovered; "unreadable" when the manifest cannot be read
    std::string kind;               // track or training
    std::uint64_t frames = 0;       // rows of frames.csv
    std::uint64_t bytes = 0;        // every file of the folder
    bool fetched = false;           // kFetchedFile present
};

// Every take folder under `root` (a folder with a manifest.yaml or frames.csv), oldest first (session ids
// sort by their start time). A missing root lists nothing.
std::vector<TakeListing> list_takes(const std::filesystem::path& root);

// Marks take `id` under `root` as fetched. Refused (with the reason) for an unknown id, a path instead of an
// id, or a take still open.
Status mark_fetched(const std::filesystem::path& root, const std::string& id);

struct RetentionPolicy {
    std::uint64_t keep_free_bytes = 0;  // 0: never prune
    bool prune_unfetched = false;       // also takes the host has no copy of (only when asked)
};

// Removes the oldest closed or recovered takes, fetched ones only unless the policy says otherwise, until
// `free_bytes()` reaches keep_free_bytes. Never an open take. Returns one line per removed take and one if
// the goal could not be reached.
std::vector<std::string> prune_takes(const std::filesystem::path& root, const RetentionPolicy& policy,
                                     const std::function<std::uint64_t()>& free_bytes);

}  // namespace facecap::session
