// `facecap studio --track` / `--session`: a tracked take as the studio reviews it (docs/studio.md, "Reviewing
// a tracked take"): its frames, and per frame the tracked state, view, residual and parameters. Read with the
// readers `facecap plot` (params.csv) and `facecap replay` (a session's manifest, frames.csv and recorded
// frames) use; the studio itself only sees this plain data.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/face_model.hpp"
#include "sequence.hpp"

namespace facecap::tools::studio {

struct TakeFrame {
    SequenceItem item;  // the frame in Take::sequence; item.stem is its stem in the studio and the fit folder
    std::uint64_t seq = 0;  // a session's frame number; the row number (0, 1, ...) of a track output
    std::string state;  // tracking | lost | recovering | error (not read) | dropped | not_tracked | no_row
    int view = -1;      // the bundle's view, -1 without a fit
    double residual = std::numeric_limits<double>::quiet_NaN();  // ||r||^2 of the fit
    double relative = std::numeric_limits<double>::quiet_NaN();  // residual / the view's training residual
    std::optional<tracker::FaceParams> params;                   // as tracked, in the bundle's AU selection
};

struct Take {
    std::string kind;            // track | session
    std::filesystem::path path;  // the track output folder or the session folder
    std::string model;           // the bundle's path
    std::shared_ptr<const tracker::ModelBundle> bundle;
    Sequence sequence;              // where the frames are read from
    std::vector<TakeFrame> frames;  // in the take's order
    std::string note;               // e.g. why the stems were made up, or a cut recording
};

// A `facecap track` output folder (its params.csv) over the frames of `sequence`, matched by stem, tracked
// with the bundle `model` (its AUs must be the params.csv columns). Throws naming the file and the problem.
Take load_track_take(const std::filesystem::path& track, const std::filesystem::path& sequence,
                     const std::string& model);

// A facecapd session with recorded frames (record.frames: y4m or jpeg): the frames from its frames.y4m or
// JPEG folder, matched to frames.csv by frame number, and the bundle of its manifest (`model`, when given,
// instead; the CRC-32 is checked). Throws naming the file and the problem (a take without frames names
// record.frames).
Take load_session_take(const std::filesystem::path& session, const std::string& model);

// A stem the fit folder can hold as a file name: 1-100 of [A-Za-z0-9_.-], not starting with '.'.
bool is_safe_stem(const std::string& stem);

}  // namespace facecap::tools::studio
