// facecap: host command line for models and parameter files.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"

namespace ft = facecap::tracker;

int main(int argc, char** argv) {
    CLI::App app{"facecap: CANDIDE-3 facial tracking tools"};
    app.require_subcommand(1);

    std::string wfm_path;
    auto* model_cmd = app.add_subcommand("model", "Validate a CANDIDE-3 .wfm file and list its units");
    model_cmd->add_option("wfm", wfm_path, "the .wfm file")->required();

    std::string gsa_path;
    auto* gsa_cmd = app.add_subcommand("gsa", "Validate a .gsa file and print its values");
    gsa_cmd->add_option("gsa", gsa_path, "the .gsa file")->required();

    CLI11_PARSE(app, argc, argv);
    try {
        if (*model_cmd) {
            const auto m = ft::CandideModel::load(wfm_path);
            std::printf("%s: %s, %d vertices, %d faces, %zu animation units, %zu shape units\n", wfm_path.c_str(),
                        m.version.c_str(), m.vertex_count(), m.face_count(), m.animation_units.size(),
                        m.shape_units.size());
            for (std::size_t i = 0; i < m.animation_units.size(); ++i)
                std::printf("  AU %2zu %-24s %s\n", i, m.animation_units[i].key.c_str(), m.animation_units[i].name.c_str());
            for (std::size_t i = 0; i < m.shape_units.size(); ++i)
                std::printf("  SU %2zu %-24s %s\n", i, m.shape_units[i].key.c_str(), m.shape_units[i].name.c_str());
        } else if (*gsa_cmd) {
            std::fputs(ft::format_gsa(ft::read_gsa(gsa_path)).c_str(), stdout);
        }
    } catch (const ft::InputError& e) {
        std::cerr << "facecap: " << e.what() << "\n";
        return 2;
    }
    return 0;
}
