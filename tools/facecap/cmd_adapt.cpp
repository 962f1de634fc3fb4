// `facecap adapt`: fits CANDIDE-3 to the landmarks of training images; writes GSA files, vertices.csv,
// overlays and a fit report.
#include <algorithm>
#include <cstdio>
#include <map>

#include "commands.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/gsa.hpp"
#include "outputs.hpp"
#include "overlay.hpp"
#include "progress.hpp"
#include "person_file.hpp"
#include "sequence.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

struct Options {
    std::string sequence, frames, list, markup, out, wfm, aus, person = "prefix";
    bool loo = false, no_overlays = false;
};

int run(const Options& o) {
    const ft::CandideModel model = ft::CandideModel::load(o.wfm);
    const Sequence seq = Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                                        o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
    std::optional<ft::Markup> markup;
    if (!o.markup.empty()) {
        markup = ft::parse_markup(o.markup);
        if (!markup) throw std::invalid_argument("--markup must be fgnet68, ibug68 or imm58");
    }
    ft::AdaptOptions opt;
    opt.aus = o.aus.empty() ? ft::AuSelection::thesis_six(model) : ft::AuSelection::parse(model, o.aus);

    fs::create_directories(o.out);
    std::optional<OverlayWriter> overlays;
    if (!o.no_overlays) overlays.emplace(fs::path(o.out) / "overlays");

    // Load landmarks (and image sizes) and group the images by person.
    std::vector<ft::Landmarks> lms;
    std::vector<cv::Mat> images;
    std::map<std::string, std::vector<std::size_t>> persons;
    Progress reading("adapt: reading", "images", seq.items().size(), Progress::stderr_is_tty());
    for (const auto& it : seq.items()) {
        cv::Mat img = seq.load_image(it);
        lms.push_back(seq.load_landmarks(it, markup, img.size()));
        if (!o.no_overlays) images.push_back(img);
        persons[o.person == "one" ? std::string("all") : person_of(it.stem)].push_back(lms.size() - 1);
        reading.step();
    }
    reading.finish();
    std::fprintf(stderr, "adapt: %zu images, %zu person(s), AUs %s\n", lms.size(), persons.size(),
                 opt.aus.to_string(model).c_str());

    std::vector<ft::ImageFit> fits(lms.size());
    std::vector<std::string> person_of_image(lms.size());
    PersonFile person_file;
    for (const auto& [person, idx] : persons) {
        std::vector<ft::Landmarks> group;
        for (std::size_t i : idx) group.push_back(lms[i]);
        const ft::PersonFit pf = ft::adapt_person(model, group, opt);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            fits[idx[k]] = pf.images[k];
            person_of_image[idx[k]] = person;
        }
        person_file.persons[person] = pf.shape;
        std::fprintf(stderr, "adapt: person %s fitted (%zu images)\n", person.c_str(), idx.size());
    }
    person_file.aus = opt.aus.to_string(model);
    write_person_file(fs::path(o.out) / "persons.yaml", person_file);

    VerticesCsv csv(fs::path(o.out) / "vertices.csv", model.vertex_count());
    std::FILE* report = open_for_write(fs::path(o.out) / "report.csv");
    std::fprintf(report, "image,person,error,energy_px2,rx,ry,rz,scale,tx,ty\n");
    std::vector<ft::FrameScore> scores;
    Progress writing("adapt: writing", "images", lms.size(), Progress::stderr_is_tty());
    for (std::size_t i = 0; i < lms.size(); ++i) {
        const auto& it = seq.items()[i];
        const ft::PersonShape& shape = person_file.persons[person_of_image[i]];
        const Eigen::Matrix2Xd v = ft::fitted_vertices(model, shape, opt.aus, fits[i]);
        csv.row(it.stem, &v);
        const ft::Gsa gsa = ft::to_gsa(model, fits[i].pose, shape.sigma, ft::expand_alpha(model, opt.aus, fits[i].alpha));
        ft::write_gsa(fs::path(o.out) / (it.stem + ".gsa"), gsa);
        scores.push_back(ft::score_frame(&v, lms[i]));
        const auto& p = fits[i].pose;
        std::fprintf(report, "%s,%s,%.5f,%.1f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n", it.stem.c_str(), person_of_image[i].c_str(),
                     scores.back().error, fits[i].energy, p.rx, p.ry, p.rz, p.scale, p.tx, p.ty);
        if (overlays) {
            cv::Mat bgr = overlay_canvas(images[i]);
            draw_mesh(bgr, model, v, {0, 255, 255});
            draw_landmarks(bgr, v, lms[i]);
            overlays->write(it.stem, bgr);
        }
        csv.flush();
        std::fflush(report);
        writing.step();
    }
    writing.finish();
    std::fclose(report);
    const ft::ErrorSummary sum = ft::summarize(scores);
    std::printf("adapt: %d images, fit error mean %.4f median %.4f p90 %.4f max %.4f (points.yaml measure)\n", sum.frames,
                sum.mean, sum.median, sum.p90, sum.max);

    if (o.loo) {
        // Leave one point out: refit each person without point k, measure the error at k alone.
        const auto pts = ft::scored_points(lms.front().markup);
        std::FILE* loo = open_for_write(fs::path(o.out) / "leave_one_out.csv");
        std::fprintf(loo, "point,fit_error,left_out_error\n");
        double total = 0;
        for (std::size_t k = 0; k < pts.size(); ++k) {
            const int lmk = ft::markup_index(*pts[k], lms.front().markup);
            ft::AdaptOptions lo = opt;
            lo.skip_landmarks = {lmk};
            double err = 0, fit_err = 0;
            for (const auto& [person, idx] : persons) {
                std::vector<ft::Landmarks> group;
                for (std::size_t i : idx) group.push_back(lms[i]);
                const ft::PersonFit pf = ft::adapt_person(model, group, lo);
                for (std::size_t j = 0; j < idx.size(); ++j) {
                    const Eigen::Matrix2Xd v = ft::fitted_vertices(model, pf.shape, opt.aus, pf.images[j]);
                    err += ft::score_frame(&v, group[j]).point_error[k];
                    fit_err += scores[idx[j]].point_error[k];
                }
            }
            err /= static_cast<double>(lms.size());
            fit_err /= static_cast<double>(lms.size());
            total += err;
            std::fprintf(loo, "%s,%.5f,%.5f\n", pts[k]->name, fit_err, err);
        }
        std::fclose(loo);
        std::printf("adapt: leave-one-point-out mean error %.4f over %zu points\n", total / static_cast<double>(pts.size()),
                    pts.size());
    }
    return 0;
}

}  // namespace

void register_adapt(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("adapt", "Fit CANDIDE-3 to the landmarks of training images");
    c->add_option("--sequence", o->sequence, "DIR (images/ + points/, or flat) or a .y4m file")->required();
    c->add_option("--frames", o->frames, "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->list, "file of stems, one per line");
    c->add_option("--markup", o->markup, "fgnet68|ibug68|imm58 (default from the file: .asf imm58, .pts fgnet68)");
    c->add_option("--out", o->out, "output folder")->required();
    c->add_option("--wfm", o->wfm, "CANDIDE-3 model")->default_val(default_wfm());
    c->add_option("--aus", o->aus, "animation units fitted (default: the six of thesis 3.8)");
    c->add_option("--person", o->person, "prefix: one shape per stem prefix before '-' or '_'; one: a single person")
        ->check(CLI::IsMember({"prefix", "one"}));
    c->add_flag("--leave-one-out", o->loo, "also report the leave-one-point-out error");
    c->add_flag("--no-overlays", o->no_overlays, "skip the overlay images");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
