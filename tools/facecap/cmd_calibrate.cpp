// `facecap calibrate --images DIR | --session DIR --out CAMERA.yaml`: the lens calibration of the unit's
// camera from chessboard frames (docs/hal.md "Calibrating the lens"). Host only (OpenCV calib3d).
#include <cstdio>
#include <memory>
#include <regex>
#include <stdexcept>

#include "commands.hpp"
#include "lens_calibration.hpp"
#include "sequence.hpp"
#include "session_input.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;

namespace {

struct Options {
    std::string images, session, out, board = "9x6", frames;
    double square_mm = 25;
    bool free_k3 = false;
};

Chessboard parse_board(const std::string& s) {
    static const std::regex re("([0-9]+)x([0-9]+)");
    std::smatch m;
    if (!std::regex_match(s, m, re))
        throw std::invalid_argument("--board " + s + ": expected COLSxROWS, e.g. 9x6");
    Chessboard b;
    b.inner = {std::stoi(m[1]), std::stoi(m[2])};
    if (b.inner.width < 3 || b.inner.height < 3 || b.inner.width > 40 || b.inner.height > 40)
        throw std::invalid_argument("--board " + s + ": 3 to 40 inner corners per side");
    return b;
}

// The frames a session recorded: its manifest's frames_file, else a training take's frames.
fs::path session_frames(const fs::path& dir) {
    const std::string named = read_session_manifest(dir).root.get("frames_file");
    for (const fs::path& p : {named.empty() ? fs::path() : dir / named, dir / "training" / "frames.y4m",
                              dir / "frames.y4m", dir / "frames"})
        if (!p.empty() && fs::exists(p)) return p;
    throw std::runtime_error(dir.string() +
                             ": the take has no recorded frames (record.frames, or a calibration take)");
}

int run(const Options& o) {
    Chessboard board = parse_board(o.board);
    board.square_mm = o.square_mm;
    const fs::path source = o.session.empty() ? fs::path(o.images) : session_frames(o.session);
    const Sequence seq = Sequence::open(source, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames));
    std::vector<std::pair<std::string, cv::Mat>> frames;
    for (const SequenceItem& it : seq.items()) frames.emplace_back(it.stem, seq.load_image(it));
    if (frames.empty()) throw std::runtime_error(source.string() + ": no frames");
    LensCalibrationOptions options;
    options.free_k3 = o.free_k3;
    const LensCalibration r = calibrate_lens(frames, board, options);
    write_opencv_calibration(o.out, r);
    const board::Calibration& c = r.calibration;
    std::printf("calibrate: %zu of %zu frames with the %dx%d chessboard, RMS reprojection error %.4f px\n",
                r.used.size(), frames.size(), board.inner.width, board.inner.height, r.rms_px);
    std::printf(
        "calibrate: fc [%.3f, %.3f] cc [%.3f, %.3f] kc [%.5f, %.5f, %.5f, %.5f, %.5f] at %dx%d -> %s\n",
        c.fc[0], c.fc[1], c.cc[0], c.cc[1], c.kc[0], c.kc[1], c.kc[2], c.kc[3], c.kc[4], c.image_size.width,
        c.image_size.height, o.out.c_str());
    std::printf("board file: calibration.file: %s (or these keys)\n%s", o.out.c_str(), board_keys(c).c_str());
    return 0;
}

}  // namespace

void register_calibrate(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c =
        app.add_subcommand("calibrate", "Calibrate the camera's lens from chessboard frames (host only)");
    auto* images = c->add_option("--images", o->images, "folder (or .y4m) of chessboard frames");
    c->add_option("--session", o->session, "a calibration take facecapd recorded (its frames)")
        ->excludes(images);
    c->add_option("--out", o->out, "OpenCV calibration YAML to write (the board's calibration.file)")
        ->required();
    c->add_option("--board", o->board, "inner corners COLSxROWS (default 9x6)");
    c->add_option("--square-mm", o->square_mm, "side of a square in mm (default 25)")
        ->check(CLI::PositiveNumber);
    c->add_option("--frames", o->frames, "START:STOP:STEP of the frames to use");
    c->add_flag("--free-k3", o->free_k3, "estimate k3 too (default: k3 = 0)");
    c->callback([o, &action] {
        if (o->images.empty() == o->session.empty())
            throw CLI::ValidationError("give one of --images and --session");
        action = [o] { return run(*o); };
    });
}

}  // namespace facecap::tools
