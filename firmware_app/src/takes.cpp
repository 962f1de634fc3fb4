// facecapd --list-sessions, --mark-fetched and the retention of old takes.
#include "takes.hpp"

#include "facecap/hal/exit_code.hpp"
#include "facecap/session/catalog.hpp"
#include "facecap/session/recorder.hpp"

namespace facecap::daemon {

namespace {
constexpr double kMiB = 1024.0 * 1024.0;
}  // namespace

int print_takes(const DaemonConfig& cfg, std::FILE* out) {
    const auto takes = session::list_takes(cfg.sessions_root);
    std::fprintf(out, "%-40s %-10s %-8s %8s %10s %s\n", "session", "status", "kind", "frames", "MiB", "fetched");
    std::uint64_t bytes = 0, fetched = 0;
    for (const auto& t : takes) {
        std::fprintf(out, "%-40s %-10s %-8s %8llu %10.1f %s\n", t.id.c_str(), t.status.c_str(),
                     t.kind.empty() ? "-" : t.kind.c_str(), static_cast<unsigned long long>(t.frames),
                     static_cast<double>(t.bytes) / kMiB, t.fetched ? "yes" : "no");
        bytes += t.bytes;
        fetched += t.fetched ? 1 : 0;
    }
    std::fprintf(out, "%zu take(s) in %s, %.1f MiB, %llu fetched\n", takes.size(), cfg.sessions_root.c_str(),
                 static_cast<double>(bytes) / kMiB, static_cast<unsigned long long>(fetched));
    return kExitOk;
}

int mark_fetched_command(const DaemonConfig& cfg, const std::string& id) {
    const Status s = session::mark_fetched(cfg.sessions_root, id);
    if (!s) {
        std::fprintf(stderr, "facecapd: --mark-fetched: %s\n", s.error().c_str());
        return kExitFailure;
    }
    std::printf("%s marked fetched\n", id.c_str());
    return kExitOk;
}

void apply_retention(const DaemonConfig& cfg, const std::function<void(const std::string&)>& log) {
    if (cfg.keep_free_mib == 0) return;
    const session::RetentionPolicy policy{cfg.keep_free_mib * 1024 * 1024, cfg.prune_unfetched};
    const auto free = [&cfg] {
        try {
            return session::free_disk_bytes(cfg.sessions_root);
        } catch (const std::exception&) {
            return std::uint64_t{0};
        }
    };
    for (const auto& line : session::prune_takes(cfg.sessions_root, policy, free)) log("retention: " + line);
}

}  // namespace facecap::daemon
