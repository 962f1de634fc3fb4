// Digest of the fixed-point tracker on real Talking Face frames; the output must be identical on x86-64 and
// aarch64 (facecap_add_bitexact_test). Training uses Eigen float/double products whose vectorised rounding
// may differ between CPUs, so only the native build trains: it writes the bundle's bytes to BUNDLE and the
// ARM build (compiled without TRACKER_DIGEST_TRAINS) loads that file. compare-digests.sh always runs the
// native twin first, so the file is fresh; both sides print the bundle's hash. The start is the bundle's mean
// parameters (bytes from the bundle, no libm fit on the way). The kernels of every ISA this CPU has (scalar,
// SSE2 and AVX2, or NEON) track, and their results must be identical.
// Usage: tracker_digest DATA FRAMES BUNDLE
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/tracker.hpp"
#include "digest.hpp"
#include "tracker_fixture.hpp"

namespace ft = facecap::tracker;
namespace fs = std::filesystem;
using facecap::test::Fnv;

namespace {

std::string frame_file(const fs::path& data, const char* dir, int i, const char* ext) {
    char n[96];
    std::snprintf(n, sizeof n, "talking_face/%s/franck_%05d.%s", dir, i, ext);
    return (data / n).string();
}

#if defined(TRACKER_DIGEST_TRAINS)
// The shared Talking Face bundle of the tracker tests (adapt 0:500:20, train), read from DATA.
std::vector<std::uint8_t> train_bundle_bytes(const fs::path& data) {
    ::setenv("FACECAP_DATA", data.c_str(), 1);
    return ft::serialize_bundle(facecap::test::talking_face_training().bundle);
}

void write_atomically(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    const fs::path tmp = path.string() + ".tmp" + std::to_string(static_cast<long>(::getpid()));
    {
        std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
        o.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
        if (!o) throw std::runtime_error(tmp.string() + ": cannot write the bundle");
    }
    fs::rename(tmp, path);
}
#else
std::vector<std::uint8_t> read_bytes(const fs::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f)
        throw std::runtime_error(
            path.string() +
            ": cannot open the bundle the native tracker_digest writes (run the native twin "
            "first; compare-digests.sh does)");
    return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
#endif

struct Run {
    std::uint64_t params_hash = 0;
    long iterations = 0, evaluations = 0, lost = 0;
};

Run track(const ft::ModelBundle& b, const std::vector<cv::Mat>& frames, ft::internal::Isa isa) {
    auto tracker = ft::internal::make_fixed_tracker(b, {}, isa);
    tracker->reset(b.mean_params);
    Fnv h;
    Run r;
    for (const auto& f : frames) {
        const ft::TrackResult t = tracker->track(f);
        const Eigen::VectorXd p = t.params.to_vector();
        for (Eigen::Index i = 0; i < p.size(); ++i) h.f64(p[i]);
        h.f64(t.residual);
        h.u64(static_cast<std::uint64_t>(t.state));
        h.u64(static_cast<std::uint64_t>(t.iterations));
        h.u64(static_cast<std::uint64_t>(t.evaluations));
        h.u64(static_cast<std::uint64_t>(t.out_of_frame));
        r.iterations += t.iterations;
        r.evaluations += t.evaluations;
        r.lost += t.state == ft::TrackState::Lost ? 1 : 0;
    }
    r.params_hash = h.h;
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        if (argc < 4) {
            std::fprintf(stderr, "usage: tracker_digest DATA FRAMES BUNDLE\n");
            return 2;
        }
        const fs::path data = argv[1];
        const int n = std::atoi(argv[2]);
        const fs::path bundle_path = argv[3];
        if (n < 1 || n > 500) {
            std::fprintf(stderr, "tracker_digest: FRAMES must be 1..500, not '%s'\n", argv[2]);
            return 2;
        }
        if (!fs::exists(frame_file(data, "images", 0, "jpg"))) {
            std::fprintf(stderr, "tracker_digest: %s not found (give the shared data folder)\n",
                         frame_file(data, "images", 0, "jpg").c_str());
            return 2;
        }
#if defined(TRACKER_DIGEST_TRAINS)
        const std::vector<std::uint8_t> bytes = train_bundle_bytes(data);
        write_atomically(bundle_path, bytes);
#else
        const std::vector<std::uint8_t> bytes = read_bytes(bundle_path);
#endif
        const ft::ModelBundle b = ft::parse_bundle(bytes, bundle_path.string());
        Fnv bundle_hash;
        bundle_hash.bytes(bytes.data(), bytes.size());

        std::vector<cv::Mat> frames;
        Fnv luma;
        for (int i = 0; i < n; ++i) {
            frames.push_back(facecap::hal::read_luma(frame_file(data, "images", i, "jpg")));
            luma.image(frames.back());
        }
        const Run best = track(b, frames, ft::internal::best_isa());
        for (ft::internal::Isa isa : ft::internal::available_isas()) {
            if (isa == ft::internal::best_isa()) continue;
            if (track(b, frames, isa).params_hash != best.params_hash) {
                std::printf("the %s kernels track differently from the %s ones\n", ft::internal::to_string(isa),
                            ft::internal::to_string(ft::internal::best_isa()));
                return 1;
            }
        }
        // Same text on every CPU: which kernels ran is not part of the digest.
        std::printf("bundle %016" PRIx64 " luma %016" PRIx64
                    " frames %d iterations %ld evaluations %ld lost %ld "
                    "params %016" PRIx64 "\n",
                    bundle_hash.h, luma.h, n, best.iterations, best.evaluations, best.lost, best.params_hash);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tracker_digest: %s\n", e.what());
        return 1;
    }
}
