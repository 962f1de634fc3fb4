// `facecap train`: texture models and update matrices per view from adapted training images -> model bundle.
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>

#include "commands.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/training.hpp"
#include "person_file.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, fits, frames, list, out, wfm, views = "0", name;
    int modes = 0;
    double variance = 0.9;
    bool components = false;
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

std::string utc_date(fs::file_time_type t) {
    const auto sys = std::chrono::time_point_cast<std::chrono::system_clock::duration>(std::chrono::file_clock::to_sys(t));
    const std::time_t tt = std::chrono::system_clock::to_time_t(sys);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&tt));
    return buf;
}

int run(const Options& o) {
    const auto t0 = std::chrono::steady_clock::now();
    ft::ModelBundle b;
    {
        std::ifstream f(o.wfm, std::ios::binary);
        if (!f) throw std::runtime_error(o.wfm + ": cannot open the model file");
        std::ostringstream ss;
        ss << f.rdbuf();
        b.wfm_text = ss.str();
    }
    b.model = ft::CandideModel::parse(b.wfm_text, o.wfm);
    const PersonFile persons = read_person_file(fs::path(o.fits) / "persons.yaml");
    b.aus = persons.aus;
    b.selection = ft::AuSelection::parse(b.model, b.aus);
    b.name = o.name.empty() ? fs::path(o.out).stem().string() : o.name;

    const Sequence seq = Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    std::vector<ft::TrainingSample> samples;
    fs::file_time_type newest{};
    Eigen::VectorXd mean_p;
    for (const auto& it : seq.items()) {
        const fs::path gsa_path = fs::path(o.fits) / (it.stem + ".gsa");
        const ft::Gsa gsa = ft::read_gsa(gsa_path);
        newest = std::max(newest, fs::last_write_time(gsa_path));
        ft::Pose pose;
        std::vector<double> sigma, alpha_full;
        ft::from_gsa(b.model, gsa, gsa_path.string(), pose, sigma, alpha_full);
        const std::string person = persons.persons.count(person_of(it.stem)) ? person_of(it.stem) : std::string("all");
        auto pit = persons.persons.find(person);
        if (pit == persons.persons.end())
            throw std::runtime_error(o.fits + "/persons.yaml: no shape for person '" + person_of(it.stem) + "'");
        ft::TrainingSample s;
        s.name = it.stem;
        s.frame = seq.load_image(it);
        s.base = ft::person_base(b.model, pit->second);
        s.params.pose = pose;
        s.params.alpha = ft::select_alpha(b.selection, alpha_full);
        const Eigen::VectorXd p = s.params.to_vector();
        mean_p = mean_p.size() ? Eigen::VectorXd(mean_p + p) : p;
        samples.push_back(std::move(s));
    }
    b.mean_params = ft::FaceParams::from_vector(mean_p / static_cast<double>(samples.size()));
    // One person: its shape. Several (a generic model): the mean shape.
    b.shape.sigma.assign(b.model.shape_units.size(), 0.0);
    b.shape.asym.assign(ft::asymmetric_term_names().size(), 0.0);
    for (const auto& [name, shape] : persons.persons)
        for (std::size_t i = 0; i < shape.sigma.size() && i < b.shape.sigma.size(); ++i) {
            b.shape.sigma[i] += shape.sigma[i] / static_cast<double>(persons.persons.size());
            if (i < shape.asym.size()) b.shape.asym[i] += shape.asym[i] / static_cast<double>(persons.persons.size());
        }
    b.created = utc_date(newest);

    ft::TrainOptions topt;
    topt.aus = b.selection;
    topt.modes = o.modes;
    topt.variance = o.variance;
    topt.steps.steps = o.steps;
    b.steps = topt.steps;
    topt.progress = [](const std::string& line) { std::fprintf(stderr, "train: %s\n", line.c_str()); };
    ft::NormalizedFaceOptions face_opt;
    face_opt.component_sensitive = o.components;
    for (double yaw : parse_views(o.views)) {
        b.views.push_back(ft::train_view(b.model, samples, ft::ViewSpec::for_yaw(yaw), face_opt, topt));
        b.quantized.push_back(ft::quantize_view(b.views.back()));
        const auto& v = b.views.back();
        std::printf("train: view %+.0f: %d images, %d pixels, %d modes (%.1f %% of the variance), cond(G) %.1f\n", yaw,
                    v.images, v.lut.pixel_count(), v.texture.mode_count(), 100 * v.texture.variance_explained, v.condition);
    }
    ft::save_bundle(o.out, b);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("train: wrote %s (%zu views, AUs %s) in %.1f s\n", o.out.c_str(), b.views.size(), b.aus.c_str(), secs);
    return 0;
}

}  // namespace

void register_train(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("train", "Build texture models and update matrices; write a model bundle (.fcm)");
    c->add_option("--sequence", o->sequence, "DIR (images/ + points/, or flat) or a .y4m file")->required();
    c->add_option("--fits", o->fits, "folder written by `facecap adapt`")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->list, "file of stems, one per line");
    c->add_option("--out", o->out, "the bundle to write")->required();
    c->add_option("--wfm", o->wfm, "CANDIDE-3 model")->default_val(default_wfm());
    auto* modes = c->add_option("--modes", o->modes, "number of eigenfaces to keep");
    c->add_option("--variance", o->variance, "fraction of the texture variance to keep")->excludes(modes);
    c->add_option("--views", o->views, "view yaws, e.g. 0,45,-45");
    c->add_flag("--components", o->components, "component-sensitive normalised face (thesis 5.1)");
    c->add_option("--steps", o->steps, "perturbation steps K of thesis 3.8")->check(CLI::Range(1, 100));
    c->add_option("--name", o->name, "model name stored in the bundle (default: the file name)");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
