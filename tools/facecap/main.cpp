// facecap: the host command line (model inspection, adapt, train, track, eval).
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include <opencv2/core.hpp>

#include "commands.hpp"
#include "facecap/hal/exit_code.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"

namespace facecap::tools {

std::string data_dir() {
    if (const char* v = std::getenv("FACECAP_DATA"); v && *v) return v;
    return FACECAP_DEFAULT_DATA;
}

std::string default_wfm() { return data_dir() + "/candide3/candide3.wfm"; }

void register_model(CLI::App& app, std::function<int()>& action) {
    auto wfm = std::make_shared<std::string>();
    auto* m = app.add_subcommand("model", "Validate a CANDIDE-3 .wfm file and list its units");
    m->add_option("wfm", *wfm, "the .wfm file")->default_val(default_wfm());
    m->callback([wfm, &action] {
        action = [wfm] {
            const auto model = tracker::CandideModel::load(*wfm);
            std::printf("%s: %s, %d vertices, %d faces, %zu animation units, %zu shape units\n", wfm->c_str(),
                        model.version.c_str(), model.vertex_count(), model.face_count(), model.animation_units.size(),
                        model.shape_units.size());
            for (std::size_t i = 0; i < model.animation_units.size(); ++i)
                std::printf("  AU %2zu %-28s %s\n", i, model.animation_units[i].key.c_str(),
                            model.animation_units[i].name.c_str());
            for (std::size_t i = 0; i < model.shape_units.size(); ++i)
                std::printf("  SU %2zu %-28s %s\n", i, model.shape_units[i].key.c_str(), model.shape_units[i].name.c_str());
            return 0;
        };
    });
    auto gsa = std::make_shared<std::string>();
    auto* g = app.add_subcommand("gsa", "Validate a .gsa file and print it");
    g->add_option("gsa", *gsa, "the .gsa file")->required();
    g->callback([gsa, &action] {
        action = [gsa] {
            std::fputs(tracker::format_gsa(tracker::read_gsa(*gsa)).c_str(), stdout);
            return 0;
        };
    });
}

}  // namespace facecap::tools

int main(int argc, char** argv) {
    namespace t = facecap::tools;
    CLI::App app{"facecap: CANDIDE-3 facial tracking tools"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "facecap " FACECAP_VERSION);
    std::function<int()> action;
    t::register_model(app, action);
    t::register_adapt(app, action);
    t::register_train(app, action);
    t::register_markers(app, action);
    t::register_track(app, action);
    t::register_eval(app, action);
    t::register_plot(app, action);
#ifdef FACECAP_HAVE_STUDIO
    t::register_studio(app, action);
#endif
    t::register_pick(app, action);
    t::register_enrol(app, action);
    t::register_replay(app, action);
#ifdef FACECAP_HAVE_CALIB3D
    t::register_calibrate(app, action);
#endif
    t::register_export(app, action);
    t::register_blend_calibrate(app, action);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {  // help and --version are "errors" with code 0
        return app.exit(e) == 0 ? facecap::kExitOk : facecap::kExitUsage;
    }
    try {
        return action ? action() : 0;
    } catch (const facecap::tracker::InputError& e) {
        std::cerr << "facecap: " << e.what() << "\n";
    } catch (const facecap::hal::ImageError& e) {
        std::cerr << "facecap: " << e.what() << "\n";
    } catch (const cv::Exception& e) {
        std::cerr << "facecap: " << e.msg << "\n";
    } catch (const std::exception& e) {
        std::cerr << "facecap: " << e.what() << "\n";
    }
    return facecap::kExitFailure;
}
