// systemd notification (sd_notify): READY, WATCHDOG, STOPPING, STATUS. No-ops when not run by systemd.
#pragma once

#include <chrono>
#include <optional>
#include <string>

namespace facecap::daemon {

void notify_ready(const std::string& status);
void notify_status(const std::string& status);
void notify_watchdog();
void notify_stopping();
// The watchdog interval systemd asks for (WatchdogSec=), or nullopt when there is none.
std::optional<std::chrono::microseconds> watchdog_interval();

}  // namespace facecap::daemon
