// The takes on the unit from facecapd's side: `--list-sessions`, `--mark-fetched ID` and the retention of
// sessions.keep_free_mib (docs/daemon.md, "Takes off the unit"; the listing itself is facecap::session's).
#pragma once

#include <cstdio>
#include <functional>
#include <string>

#include "daemon_config.hpp"

namespace facecap::daemon {

// One line per take under cfg.sessions_root (id, status, kind, frames, MiB, fetched) and a total; exit code.
int print_takes(const DaemonConfig& cfg, std::FILE* out);
// Marks take `id` fetched; exit code (the refusal's reason on stderr).
int mark_fetched_command(const DaemonConfig& cfg, const std::string& id);
// Applies sessions.keep_free_mib / sessions.prune_unfetched; `log` gets one line per removed take.
void apply_retention(const DaemonConfig& cfg, const std::function<void(const std::string&)>& log);

}  // namespace facecap::daemon
