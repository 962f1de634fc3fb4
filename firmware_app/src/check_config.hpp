// `facecapd --check-config`: the board file, the model and the hardware the board names (camera, GPIO chip
// and lines, the RTU serial device), each probed through the HAL and reported on one line: OK, FAILED
// (naming the device or file), NOT CHECKED (why) or WARNING. `--offline` checks the files only (CI, the
// service's ExecStartPre). docs/daemon.md, "Checking a configuration".
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "model_store.hpp"

namespace facecap::daemon {

// note: nothing wrong, but worth knowing (no model installed yet); warning: works, but unsafe or unusual.
enum class CheckOutcome { ok, failed, not_checked, note, warning };
std::string_view check_outcome_name(CheckOutcome o);  // "OK", "FAILED", "NOT CHECKED", "NOTE", "WARNING"

struct CheckLine {
    std::string part;  // "board", "model", "camera", "gpio", "rtu", "downstream", "control", "sessions"
    CheckOutcome outcome = CheckOutcome::ok;
    std::string detail;  // what was found, or the reason naming the device or file
};

// The hardware probes, a seam for tests. Each opens the device the board names and releases it before
// returning a description of what it found; it throws (what() names the device and the problem) when the
// device is not there or refuses. hal_probes() opens them through the board factory and the HAL.
struct DeviceProbes {
    std::function<std::string(const board::BoardConfig&)> camera;  // opens and configures, never starts
    std::function<std::string(const board::BoardConfig&)> gpio;    // requests the button and LED lines
    std::function<std::string(const std::string& device)> serial;  // the RTU device: a character device
};
DeviceProbes hal_probes();

struct CheckOptions {
    bool offline = false;  // files only: no device is opened
};

// The start-up model (model.path with tracker.init); its problems are ConfigErrors naming model.path or
// tracker.init and the file. No file at model.path (a freshly installed unit): an empty slot, the daemon
// starts without a model and waits for one to be copied into the model store and selected.
std::unique_ptr<ModelSlot> load_startup_model(const DaemonConfig& cfg);
// Whether a file (or anything) is at model.path.
bool model_installed(const DaemonConfig& cfg);
// What a unit without a model tells the user: how to give it one.
std::string no_model_text(const DaemonConfig& cfg);
// "<path> (<bundle name>, <n> view(s), AUs <aus>)" for the log and the report.
std::string model_line(const DaemonConfig& cfg, const tracker::ModelBundle& bundle);

// Every check of `cfg`, in the order printed. The model check loads model.path (and tracker.init).
std::vector<CheckLine> check_config(const DaemonConfig& cfg, const CheckOptions& options,
                                    const DeviceProbes& probes);
// One line per check and a verdict; returns the exit code: kExitFailure when any check FAILED.
int print_check_report(const std::vector<CheckLine>& lines, const CheckOptions& options, std::FILE* out);

}  // namespace facecap::daemon
