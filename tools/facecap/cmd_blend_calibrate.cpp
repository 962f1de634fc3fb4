// `facecap blend-calibrate --neutral TAKE --rom TAKE`: an actor's blendshape calibration from two takes the
// unit recorded (a relaxed face, then every expression to its extreme), stored with the model as NAME.blend
// (docs/blendshapes.md "Per-actor calibration"). The unit's OSC output and `facecap export` read it.
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "commands.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/tracker/blendshapes.hpp"
#include "session_input.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string neutral, rom, model, out, actor;
};

struct TakeUnits {
    std::vector<std::string> au_names;
    std::vector<std::vector<float>> rows;  // tracked frames only
};

TakeUnits tracked_units(const fs::path& session) {
    session::RowsScan scan;
    const auto rows = session::read_rows_file(session / "frames.csv", &scan);
    if (!scan.file_found) throw std::runtime_error((session / "frames.csv").string() + ": not found");
    TakeUnits t{scan.au_names, {}};
    for (const auto& r : rows)
        if (r.state == FrameState::Tracking && r.au.size() == t.au_names.size()) t.rows.push_back(r.au);
    return t;
}

int run(const Options& o) {
    const TakeUnits neutral = tracked_units(o.neutral), rom = tracked_units(o.rom);
    if (neutral.au_names != rom.au_names)
        throw std::runtime_error(o.rom + ": tracked other units than " + o.neutral + " (another model?)");
    auto c = ft::calibrate_blendshapes(neutral.au_names, neutral.rows, rom.rows);
    if (!c) throw std::runtime_error(c.error());
    const fs::path model = session_model_path(o.neutral, o.model);
    ft::BlendCalibration cal = *c;
    cal.actor = o.actor.empty() ? model.stem().string() : o.actor;
    const fs::path out = o.out.empty() ? ft::blend_calibration_path(model) : fs::path(o.out);
    ft::save_blend_calibration(out, cal);
    std::printf("blend-calibrate: neutral %zu tracked frames, range of motion %zu -> %s\n",
                neutral.rows.size(), rom.rows.size(), out.c_str());
    for (const ft::UnitRange& u : cal.units)
        std::printf("  %-8s neutral %+.4f  low %+.4f  high %+.4f\n", u.unit.c_str(), u.neutral, u.low,
                    u.high);
    for (const std::string& n : cal.notes) std::printf("  note: %s\n", n.c_str());
    return 0;
}

}  // namespace

void register_blend_calibrate(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand(
        "blend-calibrate", "An actor's blendshape calibration from a neutral and a range-of-motion take");
    c->add_option("--neutral", o->neutral, "session folder of a relaxed, neutral face")->required();
    c->add_option("--rom", o->rom, "session folder of the range of motion (every expression to its extreme)")
        ->required();
    c->add_option("--model", o->model, "the model it is for (default: the neutral take's model)");
    c->add_option("--out", o->out, "the calibration file (default: NAME.blend beside the model)");
    c->add_option("--actor", o->actor, "text stored in the file (default: the model's name)");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
