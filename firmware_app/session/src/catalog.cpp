// Listing, marking and pruning the takes under the sessions folder.
#include "facecap/session/catalog.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <ctime>
#include <system_error>

#include "facecap/session/internal/files.hpp"
#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/session_id.hpp"

namespace facecap::session {

namespace fs = std::filesystem;

namespace {

std::uint64_t folder_bytes(const fs::path& dir) {
    std::uint64_t total = 0;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec)) {
        std::error_code fe;
        if (it->is_regular_file(fe)) total += it->file_size(fe);
    }
    return total;
}

// Data rows of frames.csv: its complete lines after the header, counted in 64 KiB reads (a long take's rows
// file is never held whole: the retention pass lists every take after each take).
std::uint64_t row_count(const fs::path& rows) {
    std::ifstream in(rows, std::ios::binary);
    if (!in) return 0;
    std::array<char, 64 * 1024> buf;
    std::uint64_t lines = 0;
    while (in.read(buf.data(), buf.size()) || in.gcount() > 0)
        lines += static_cast<std::uint64_t>(std::count(buf.data(), buf.data() + in.gcount(), '\n'));
    return lines > 0 ? lines - 1 : 0;
}

TakeListing describe(const fs::path& dir) {
    TakeListing t;
    t.id = dir.filename().string();
    t.dir = dir;
    std::string text;
    internal::YamlParse m;
    if (internal::read_file(dir / "manifest.yaml", text)) m = internal::parse_yaml(text);
    t.status = m.complete ? m.root.get("status") : "unreadable";
    if (t.status.empty()) t.status = "unreadable";
    t.kind = m.complete ? m.root.get("kind") : "";
    t.frames = row_count(dir / "frames.csv");
    t.bytes = folder_bytes(dir);
    std::error_code ec;
    t.fetched = fs::exists(dir / kFetchedFile, ec);
    return t;
}

bool is_take(const fs::directory_entry& e) {
    std::error_code ec;
    return e.is_directory(ec) &&
           (fs::exists(e.path() / "manifest.yaml", ec) || fs::exists(e.path() / "frames.csv", ec));
}

}  // namespace

std::vector<TakeListing> list_takes(const fs::path& root) {
    std::vector<fs::path> dirs;
    std::error_code ec;
    for (auto it = fs::directory_iterator(root, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
        if (is_take(*it)) dirs.push_back(it->path());
    std::sort(dirs.begin(), dirs.end());
    std::vector<TakeListing> out;
    out.reserve(dirs.size());
    for (const auto& d : dirs) out.push_back(describe(d));
    return out;
}

Status mark_fetched(const fs::path& root, const std::string& id) {
    if (id.empty() || id.find('/') != std::string::npos || id == "." || id == "..")
        return Unexpected{"'" + id + "' is not a session id (a folder name under " + root.string() + ")"};
    const fs::path dir = root / id;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return Unexpected{"no session " + id + " in " + root.string()};
    const TakeListing t = describe(dir);
    if (t.status == "open") return Unexpected{"session " + id + " is still open: fetch it once it is closed"};
    const std::int64_t now = internal::clock_ns(CLOCK_REALTIME);
    std::string problem;
    if (internal::atomic_write(internal::Io::system(), dir / kFetchedFile, format_utc(now) + "\n", &problem) != 0)
        return Unexpected{problem};
    return {};
}

std::vector<std::string> prune_takes(const fs::path& root, const RetentionPolicy& policy,
                                     const std::function<std::uint64_t()>& free_bytes) {
    std::vector<std::string> lines;
    if (policy.keep_free_bytes == 0 || free_bytes() >= policy.keep_free_bytes) return lines;
    for (const TakeListing& t : list_takes(root)) {  // oldest first
        if (free_bytes() >= policy.keep_free_bytes) return lines;
        if (t.status != "closed" && t.status != "recovered") continue;
        if (!t.fetched && !policy.prune_unfetched) continue;
        std::error_code ec;
        fs::remove_all(t.dir, ec);
        lines.push_back(ec ? "could not remove " + t.id + ": " + ec.message()
                           : "removed " + t.id + " (" + std::to_string(t.bytes) + " bytes, " +
                                 (t.fetched ? "fetched" : "not fetched") + ")");
    }
    if (free_bytes() < policy.keep_free_bytes)
        lines.push_back("still only " + std::to_string(free_bytes()) + " bytes free, " +
                        std::to_string(policy.keep_free_bytes) + " asked: the takes left " +
                        (policy.prune_unfetched ? "are open" : "were not fetched (sessions.prune_unfetched)"));
    return lines;
}

}  // namespace facecap::session
