// Reading a recorded session's manifest and model on the host.
#include "session_input.hpp"

#include <zlib.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace facecap::tools {
namespace fs = std::filesystem;

namespace {

std::string file_text(const fs::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error(path.string() + ": cannot open");
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

}  // namespace

session::internal::YamlParse read_session_manifest(const fs::path& session_dir) {
    const fs::path file = session_dir / "manifest.yaml";
    if (!fs::exists(file)) throw std::runtime_error(file.string() + ": not found (not a session folder?)");
    return session::internal::parse_yaml(file_text(file));
}

fs::path session_model_path(const fs::path& session_dir, const std::string& model_override) {
    if (!model_override.empty()) return model_override;
    const fs::path manifest_path = session_dir / "manifest.yaml";
    const fs::path model = read_session_manifest(session_dir).root.get("model");
    if (model.empty())
        throw std::runtime_error(manifest_path.string() +
                                 ": no model recorded (give the bundle with --model)");
    if (!fs::exists(model))
        throw std::runtime_error(manifest_path.string() + ": model " + model.string() +
                                 " not found (give the bundle with --model)");
    return model;
}

tracker::ModelBundle session_bundle(const fs::path& session_dir, const std::string& model_override) {
    const fs::path manifest_path = session_dir / "manifest.yaml";
    const fs::path model = session_model_path(session_dir, model_override);
    tracker::ModelBundle b = tracker::load_bundle(model);
    const auto manifest = read_session_manifest(session_dir);
    const auto* info = manifest.root.find("model_info");
    const std::string want = info ? info->get("crc32") : std::string();
    if (!want.empty()) {
        const std::string bytes = file_text(model);
        char got[16];
        std::snprintf(
            got, sizeof got, "%08lx",
            crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
        if (want != got)
            throw std::runtime_error(model.string() + ": CRC-32 " + got +
                                     ", but the session was tracked with a bundle of CRC-32 " + want + " (" +
                                     manifest_path.string() + ")");
    }
    return b;
}

}  // namespace facecap::tools
