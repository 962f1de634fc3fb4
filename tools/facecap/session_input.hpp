// What the host tools read from a session folder that facecapd recorded: its manifest and the bundle it was
// tracked with (eval --session, export).
#pragma once

#include <filesystem>
#include <string>

#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/tracker/bundle.hpp"

namespace facecap::tools {

// DIR/manifest.yaml, parsed; throws naming the file when it is missing. An incomplete manifest (a take that
// was cut) is returned as far as it parsed.
session::internal::YamlParse read_session_manifest(const std::filesystem::path& session_dir);

// The bundle path a session was tracked with: `model_override` if given, else the manifest's `model`
// (throws naming the manifest when it has none or the file is gone).
std::filesystem::path session_model_path(const std::filesystem::path& session_dir,
                                         const std::string& model_override);

// The bundle a session was tracked with (session_model_path). Where the manifest has the model's CRC-32, the
// file must still have it (another bundle would give other vertices): throws naming both.
tracker::ModelBundle session_bundle(const std::filesystem::path& session_dir,
                                    const std::string& model_override);

}  // namespace facecap::tools
