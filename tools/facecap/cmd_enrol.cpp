// `facecap enrol`: the automatic first fit of picked frames with a generic bundle (no landmark files),
// refined by bootstrapping on the actor's own frames; writes a fit folder that `facecap train` reads.
#include <chrono>
#include <cstdio>
#include <ctime>

#include "commands.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/enrol.hpp"
#include "facecap/tracker/gsa.hpp"
#include "outputs.hpp"
#include "person_file.hpp"
#include "progress.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, frames, list, generic, out, model, name, kind = "float";
    int rounds = 3, folds = 5;
    double max_relative = 60;
};

int run(const Options& o) {
    const auto t0 = std::chrono::steady_clock::now();
    const ft::ModelBundle generic = ft::load_bundle(o.generic);
    const Sequence seq =
        Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                       o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    std::vector<ft::EnrolFrame> frames;
    Progress reading("enrol: reading", "frames", seq.items().size(), Progress::stderr_is_tty());
    for (const auto& item : seq.items()) {
        try {
            frames.push_back({item.stem, seq.load_image(item)});
        } catch (const hal::ImageError& e) {
            std::fprintf(stderr, "enrol: %s: %s: frame not fitted (unreadable)\n", item.stem.c_str(),
                         e.what());
        }
        reading.step();
    }
    reading.finish();
    if (frames.empty()) throw std::runtime_error(o.sequence + ": no readable frame in the selection");

    ft::EnrolOptions opt;
    opt.rounds = o.rounds;
    opt.folds = o.folds;
    opt.first.max_relative = o.max_relative;
    opt.first.kind = o.kind == "fixed" ? ft::TrackerKind::Fixed : ft::TrackerKind::Float;
    opt.bundle.name =
        o.name.empty() ? (o.model.empty() ? "actor" : fs::path(o.model).stem().string()) : o.name;
    opt.bundle.created = creation_date();
    opt.progress = [](const std::string& line) { std::fprintf(stderr, "enrol: %s\n", line.c_str()); };
    const ft::EnrolResult res = ft::enrol(generic, frames, opt);

    fs::create_directories(o.out);
    PersonFile pf;
    pf.aus = generic.aus;
    pf.persons["all"] = res.shape;
    write_person_file(fs::path(o.out) / "persons.yaml", pf);
    VerticesCsv csv(fs::path(o.out) / "vertices.csv", generic.model.vertex_count());
    std::FILE* report = open_for_write(fs::path(o.out) / "report.csv");
    std::fprintf(report, "image,fitted,relative,out_of_frame,rx,ry,rz,scale,tx,ty,reason\n");
    std::FILE* fitted = open_for_write(fs::path(o.out) / "fitted.txt");
    int n_fitted = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const ft::FrameFit& f = res.fits[i];
        const auto& p = f.params.pose;
        std::fprintf(report, "%s,%d,%.3f,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,\"%s\"\n", frames[i].name.c_str(),
                     f.fitted ? 1 : 0, f.relative, f.out_of_frame, p.rx, p.ry, p.rz, p.scale, p.tx, p.ty,
                     f.reason.c_str());
        if (!f.fitted) {
            std::fprintf(stderr, "enrol: %s: not fitted: %s\n", frames[i].name.c_str(), f.reason.c_str());
            csv.row(frames[i].name, nullptr);
            continue;
        }
        ++n_fitted;
        const Eigen::Matrix2Xd v = ft::fit_vertices(generic, f.params);
        csv.row(frames[i].name, &v);
        ft::write_gsa(fs::path(o.out) / (frames[i].name + ".gsa"), ft::fit_to_gsa(generic, f.params));
        std::fprintf(fitted, "%s\n", frames[i].name.c_str());
    }
    std::fclose(report);
    std::fclose(fitted);
    std::printf("enrol: rounds (mean relative residual, frames fitted):");
    for (std::size_t r = 0; r < res.rounds.size(); ++r)
        std::printf(" %zu: %.2f (%d)%s", r, res.rounds[r].mean_relative, res.rounds[r].fitted,
                    static_cast<int>(r) == res.best_round ? " kept" : "");
    std::printf("\n");
    if (!o.model.empty()) {
        const ft::ModelBundle actor = ft::train_actor(generic, frames, res.fits, res.shape, opt.bundle);
        ft::save_bundle(o.model, actor);
        std::printf("enrol: wrote the actor bundle %s\n", o.model.c_str());
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "enrol: %d of %zu frames fitted (%zu listed), wrote %s/*.gsa, fitted.txt, report.csv in %.1f s\n",
        n_fitted, frames.size(), seq.items().size(), o.out.c_str(), secs);
    return 0;
}

}  // namespace

void register_enrol(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("enrol",
                                 "Fit picked frames without landmark files (generic model + bootstrapping)");
    c->add_option("--sequence", o->sequence, "DIR (images/, or flat) or a .y4m file")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->list, "file of stems, one per line (e.g. written by `facecap pick`)");
    c->add_option("--generic", o->generic, "the generic bundle (e.g. <build>/models/generic_imm.fcm)")
        ->required();
    c->add_option("--out", o->out,
                  "fit folder: <stem>.gsa per fitted frame, persons.yaml, fitted.txt, report.csv")
        ->required();
    c->add_option("--model", o->model, "also write the actor bundle trained from the kept fits");
    c->add_option("--name", o->name, "actor name stored in the bundle (default: the --model file name)");
    c->add_option("--rounds", o->rounds, "bootstrapping rounds (0: the generic first fit only)")
        ->check(CLI::Range(0, 20));
    c->add_option("--folds", o->folds, "held-out folds per round")->check(CLI::Range(2, 100));
    c->add_option("--max-relative", o->max_relative, "a fit above this relative residual is not fitted");
    c->add_option("--kind", o->kind, "float | fixed tracker for the fits")
        ->check(CLI::IsMember({"fixed", "float"}));
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
