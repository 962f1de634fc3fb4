// Sub-command registration for the `facecap` host CLI.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace facecap::tools {

// Each register_* adds a sub-command; when it is chosen its callback stores the work in `action`.
void register_model(CLI::App& app, std::function<int()>& action);
void register_adapt(CLI::App& app, std::function<int()>& action);
void register_train(CLI::App& app, std::function<int()>& action);
void register_markers(CLI::App& app, std::function<int()>& action);
void register_track(CLI::App& app, std::function<int()>& action);
void register_eval(CLI::App& app, std::function<int()>& action);
void register_plot(CLI::App& app, std::function<int()>& action);
// Only when built with cpp-httplib (FACECAP_HAVE_STUDIO).
void register_studio(CLI::App& app, std::function<int()>& action);
void register_pick(CLI::App& app, std::function<int()>& action);
void register_enrol(CLI::App& app, std::function<int()>& action);
void register_replay(CLI::App& app, std::function<int()>& action);
void register_calibrate(CLI::App& app, std::function<int()>& action);  // FACECAP_HAVE_CALIB3D builds only
void register_export(CLI::App& app, std::function<int()>& action);
void register_blend_calibrate(CLI::App& app, std::function<int()>& action);

// FACECAP_DATA (environment, else the configure-time default) and the CANDIDE-3 model inside it.
std::string data_dir();
std::string default_wfm();

}  // namespace facecap::tools
