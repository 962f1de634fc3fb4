// facecap_track_count: decodes K Talking Face frames, then tracks the first N of them; used by
// toolchain/count-instructions.sh, which runs it at two values of N and divides the difference of the
// executed instruction counts by the difference of N (start-up, decoding and training cancel out). Usage:
// facecap_track_count KIND LOADED TRACKED [BUNDLE]
//   KIND = fixed (the best ISA) | fixed-scalar | fixed-sse2 | fixed-neon | float | baseline
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/adapt.hpp"
#include "tracker_bench_fixture.hpp"

namespace ft = facecap::tracker;
namespace fb = facecap::bench;

int main(int argc, char** argv) {
    try {
        if (argc < 4) {
            std::fprintf(stderr, "usage: %s KIND LOADED TRACKED [BUNDLE]\n", argv[0]);
            return 2;
        }
        const std::string kind_name = argv[1];
        const int loaded = std::atoi(argv[2]), tracked = std::atoi(argv[3]);
        if (loaded < 1 || tracked < 0 || tracked > loaded) {
            std::fprintf(stderr, "facecap_track_count: need 0 <= TRACKED <= LOADED, LOADED >= 1\n");
            return 2;
        }
        fb::Kind kind;
        if (kind_name == "fixed")
            kind = fb::Kind::Fixed;
        else if (kind_name == "fixed-scalar")
            kind = fb::Kind::FixedScalar;
        else if (kind_name == "fixed-sse2")
            kind = fb::Kind::FixedSse2;
        else if (kind_name == "fixed-neon")
            kind = fb::Kind::FixedNeon;
        else if (kind_name == "float")
            kind = fb::Kind::Float;
        else if (kind_name == "baseline")
            kind = fb::Kind::Baseline;
        else {
            std::fprintf(stderr, "facecap_track_count: unknown kind '%s'\n", kind_name.c_str());
            return 2;
        }
        const std::string data = fb::data_dir();
        const ft::ModelBundle b = argc > 4 ? ft::load_bundle(argv[4]) : fb::train_talking_face_bundle(data);
        std::vector<cv::Mat> frames;
        char name[96];
        for (int i = 0; i < loaded; ++i) {
            std::snprintf(name, sizeof name, "/talking_face/images/franck_%05d.jpg", i);
            frames.push_back(facecap::hal::read_luma(data + name));
        }
        std::snprintf(name, sizeof name, "/talking_face/points/franck_%05d.pts", 0);
        ft::AdaptOptions opt;
        opt.aus = b.selection;
        const ft::ImageFit f = ft::fit_image(b.model, b.shape, ft::read_pts(data + name), opt);
        auto tracker = fb::make_bench_tracker(b, kind);
        if (!tracker) {
            std::fprintf(stderr, "facecap_track_count: kind '%s' is not available on this CPU\n",
                         kind_name.c_str());
            return 2;
        }
        tracker->reset({f.pose, f.alpha});
        long iterations = 0, evaluations = 0;
        for (int i = 0; i < tracked; ++i) {
            const ft::TrackResult r = tracker->track(frames[static_cast<std::size_t>(i)]);
            iterations += r.iterations;
            evaluations += r.evaluations;
        }
        std::printf("kind %s loaded %d tracked %d iterations %ld evaluations %ld\n", kind_name.c_str(),
                    loaded, tracked, iterations, evaluations);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "facecap_track_count: %s\n", e.what());
        return 1;
    }
}
