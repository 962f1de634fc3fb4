// How tracking starts on a sequence's or a take's first frame: the one parser of the `tracker.init` board
// key and of the `--init` options of facecapd and `facecap track`.
#pragma once

#include <string>
#include <string_view>

#include "facecap/expected.hpp"

namespace facecap::tracker {

struct InitSpec {
    enum class Kind {
        Auto,       // the tracker's multi-start search on the first frame
        Mean,       // the bundle's mean parameters
        Gsa,        // the parameters of a GSA file
        Landmarks,  // a fit to the first frame's landmark file (host tools only: the unit has no landmarks)
    };
    Kind kind = Kind::Auto;
    std::string gsa_file;  // Kind::Gsa

    std::string text() const;  // as written: auto | mean | gsa:FILE | landmarks
};

// Parses "auto", "mean", "gsa:FILE" and, where `landmarks_allowed`, "landmarks". The refusal quotes the text
// and lists what is expected; the caller adds the key or option it came from.
Expected<InitSpec> parse_init_spec(std::string_view text, bool landmarks_allowed);

}  // namespace facecap::tracker
