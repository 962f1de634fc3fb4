// A take facecapd recorded (a session folder: manifest.yaml, frames.csv and, with record.frames, frames.y4m
// or a folder of JPEGs), as the host tools read it: `facecap replay` re-tracks it, `facecap studio --session`
// reviews it (docs/daemon.md "Replaying a take on the host", docs/studio.md "Reviewing a tracked take").
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/hal/image_io.hpp"
#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/types.hpp"
#include "facecap/tracker/bundle.hpp"
#include "tracking_stage.hpp"

namespace facecap::tools {

// What the host tools read from manifest.yaml.
struct Manifest {
    std::filesystem::path file;
    session::internal::YamlNode root;
    std::string id, frames_file, index_file, model;
    daemon::ManifestValues tracker, model_info;
};

// The value of `key` in a manifest map ("" when absent).
std::string value_of(const daemon::ManifestValues& v, const std::string& key);

// DIR/manifest.yaml of a tracked take with recorded frames; throws naming the file for an unreadable or
// incomplete manifest, a training take (not tracked on the unit) and a take recorded without its frames
// (naming the record.frames key).
Manifest read_manifest(const std::filesystem::path& dir);

// The model the take used (session_bundle): `model_override` when given, else the manifest's path; its CRC-32
// must be the recorded one (model_info.crc32). Throws naming the file.
std::unique_ptr<tracker::ModelBundle> load_session_model(const std::string& model_override,
                                                         const Manifest& m);

// The recorded frames in capture order: their sequence numbers and a reader.
class RecordedFrames {
  public:
    RecordedFrames(const std::filesystem::path& dir, const Manifest& m,
                   const std::vector<session::FrameRow>& rows);
    const std::vector<std::uint64_t>& seqs() const { return seqs_; }
    const std::string& note() const { return note_; }
    bool lossy() const { return !y4m_; }
    // The path the frames are in: frames.y4m, or the folder of <seq>.jpg.
    const std::filesystem::path& path() const { return path_; }
    // The next frame (the one of seqs()[i] for the i-th call); false when the file has no more whole frames.
    bool next(std::uint64_t seq, cv::Mat& luma);
    std::string cut() const { return y4m_ ? y4m_->cut() : std::string(); }

  private:
    std::optional<hal::Y4mReader> y4m_;
    std::filesystem::path path_;
    std::vector<std::uint64_t> seqs_;
    std::string note_;
};

}  // namespace facecap::tools
