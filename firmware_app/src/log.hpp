// facecapd's log: one line per event on stderr (the journal under systemd), whole lines from any thread.
#pragma once

#include <string>

namespace facecap::daemon {

void log_line(const std::string& line);

}  // namespace facecap::daemon
