// `facecap train`: texture models and update matrices per view from adapted training images -> model bundle.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/training.hpp"
#include "outputs.hpp"
#include "person_file.hpp"
#include "progress.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::vector<std::string> sequences;
    std::string fits, frames, list, out, wfm, views = "0", name;
    int modes = 0;
    double variance = 0.9;
    bool components = false, fill_eyes = false;
    int steps = 20;
};

std::vector<double> parse_views(const std::string& s) {
    std::vector<double> v;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
    if (v.empty()) throw std::invalid_argument("--views is empty");
    return v;
}

// The training images: one sequence (with --frames or --list), or several (e.g. training frames and the take
// frames the studio added), all frames or the --list stems of them; a stem in several is the last one's.
std::vector<std::pair<std::size_t, SequenceItem>> training_items(const Options& o,
                                                                 std::vector<Sequence>& seqs) {
    std::vector<std::pair<std::size_t, SequenceItem>> items;
    const std::optional<fs::path> list = o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list);
    if (o.sequences.size() == 1) {
        seqs.push_back(Sequence::open(o.sequences[0],
                                      o.frames.empty() ? FrameSelection{} : parse_frames(o.frames), list));
        for (const auto& it : seqs[0].items()) items.emplace_back(0, it);
        return items;
    }
    if (!o.frames.empty()) throw std::invalid_argument("--frames needs a single --sequence (use --list)");
    std::map<std::string, std::pair<std::size_t, SequenceItem>> by_stem;
    std::vector<std::string> order;
    for (std::size_t k = 0; k < o.sequences.size(); ++k) {
        seqs.push_back(Sequence::open(o.sequences[k], FrameSelection{}));
        for (const auto& it : seqs[k].items()) {
            if (!by_stem.count(it.stem)) order.push_back(it.stem);
            by_stem[it.stem] = {k, it};
        }
    }
    if (!list) {
        for (const auto& stem : order) items.push_back(by_stem[stem]);
        return items;
    }
    for (const auto& [stem, line] : read_stem_list(*list)) {
        const auto it = by_stem.find(stem);
        if (it == by_stem.end())
            throw std::runtime_error(o.list + ":" + std::to_string(line) + ": no frame with stem '" + stem +
                                     "' in any --sequence");
        items.push_back(it->second);
    }
    return items;
}

int run(const Options& o) {
    const auto t0 = std::chrono::steady_clock::now();
    std::string wfm_text;
    {
        std::ifstream f(o.wfm, std::ios::binary);
        if (!f) throw std::runtime_error(o.wfm + ": cannot open the model file");
        std::ostringstream ss;
        ss << f.rdbuf();
        wfm_text = ss.str();
    }
    const ft::CandideModel model = ft::CandideModel::parse(wfm_text, o.wfm);
    const PersonFile persons = read_person_file(fs::path(o.fits) / "persons.yaml");
    const ft::AuSelection selection = ft::AuSelection::parse(model, persons.aus);

    std::vector<Sequence> seqs;
    const std::vector<std::pair<std::size_t, SequenceItem>> items = training_items(o, seqs);
    std::vector<ft::TrainingSample> samples;
    Progress reading("train: reading", "images", items.size(), Progress::stderr_is_tty());
    for (const auto& [k, it] : items) {
        const fs::path gsa_path = fs::path(o.fits) / (it.stem + ".gsa");
        auto pit = persons.persons.find(person_of(it.stem));
        if (pit == persons.persons.end()) pit = persons.persons.find("all");
        if (pit == persons.persons.end())
            throw std::runtime_error(o.fits + "/persons.yaml: no shape for person '" + person_of(it.stem) + "'");
        ft::TrainingSample s;
        s.name = it.stem;
        s.frame = seqs[k].load_image(it);
        s.base = ft::person_base(model, pit->second);
        s.params = ft::face_params_from_gsa(model, selection, ft::read_gsa(gsa_path), gsa_path.string());
        samples.push_back(std::move(s));
        reading.step();
    }
    reading.finish();
    // One person: its shape. Several (a generic model): the mean shape.
    ft::PersonShape shape;
    shape.sigma.assign(model.shape_units.size(), 0.0);
    shape.asym.assign(ft::asymmetric_term_names().size(), 0.0);
    const double np = static_cast<double>(persons.persons.size());
    for (const auto& [name, ps] : persons.persons) {
        for (std::size_t i = 0; i < ps.sigma.size() && i < shape.sigma.size(); ++i) shape.sigma[i] += ps.sigma[i] / np;
        for (std::size_t i = 0; i < ps.asym.size() && i < shape.asym.size(); ++i) shape.asym[i] += ps.asym[i] / np;
    }

    ft::BundleOptions bopt;
    bopt.name = o.name.empty() ? fs::path(o.out).stem().string() : o.name;
    bopt.created = creation_date();
    bopt.views = parse_views(o.views);
    bopt.face.component_sensitive = o.components;
    bopt.face.fill_eye_openings = o.fill_eyes;
    bopt.train.modes = o.modes;
    bopt.train.variance = o.variance;
    bopt.train.steps.steps = o.steps;
    bopt.train.progress = [](const std::string& line) { std::fprintf(stderr, "train: %s\n", line.c_str()); };
    const ft::ModelBundle b = ft::train_bundle(wfm_text, persons.aus, shape, samples, bopt);
    for (const auto& v : b.views)
        std::printf("train: view %+.0f: %d images, %d pixels, %d modes (%.1f %% of the variance), cond(G) %.1f\n",
                    v.spec.yaw, v.images, v.lut.pixel_count(), v.texture.mode_count(), 100 * v.texture.variance_explained,
                    v.condition);
    ft::save_bundle(o.out, b);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("train: wrote %s (%zu views, AUs %s) in %.1f s\n", o.out.c_str(), b.views.size(), b.aus.c_str(), secs);
    return 0;
}

}  // namespace

void register_train(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("train", "Build texture models and update matrices; write a model bundle (.fcm)");
    c->add_option(
         "--sequence", o->sequences,
         "DIR (images/ + points/, or flat) or a .y4m file; repeated: the frames of all (a stem in several "
         "is the last one's)")
        ->required();
    c->add_option("--fits", o->fits, "folder written by `facecap adapt`")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->list, "file of stems, one per line");
    c->add_option("--out", o->out, "the bundle to write")->required();
    c->add_option("--wfm", o->wfm, "CANDIDE-3 model")->default_val(default_wfm());
    auto* modes = c->add_option("--modes", o->modes, "number of eigenfaces to keep");
    c->add_option("--variance", o->variance, "fraction of the texture variance to keep")->excludes(modes);
    c->add_option("--views", o->views, "view yaws, e.g. 0,45,-45");
    c->add_flag("--components", o->components, "component-sensitive normalised face (thesis 5.1)");
    c->add_flag("--fill-eyes", o->fill_eyes, "let the eyeball surfaces fill the eye openings of the mask");
    c->add_option("--steps", o->steps, "perturbation steps K of thesis 3.8")->check(CLI::Range(1, 100));
    c->add_option("--name", o->name, "model name stored in the bundle (default: the file name)");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
