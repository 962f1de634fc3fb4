// Digest of the fixed-point warp: a Talking Face frame (or a synthetic render) warped at many
// integer-generated poses; prints FNV-1a hashes that must be identical on x86-64 and aarch64
// (facecap_add_bitexact_test).
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "facecap/tracker/render.hpp"
#include "facecap/tracker/warp.hpp"
#include "digest.hpp"
#include "warp_test_support.hpp"

namespace ft = facecap::tracker;
namespace wt = facecap::warptest;
using facecap::test::Fnv;

namespace {

std::uint64_t frame_hash(const cv::Mat& m) {
    Fnv f;
    f.image(m);
    return f.h;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const char* env = std::getenv("FACECAP_DATA");
        const std::filesystem::path data = argc > 1 ? argv[1] : (env && *env ? env : "");
        const int poses = argc > 2 ? std::atoi(argv[2]) : 200;
        if (data.empty() || !std::filesystem::exists(data / "candide3/candide3.wfm")) {
            std::fprintf(stderr,
                         "warp_digest: candide3/candide3.wfm not found under '%s' (set FACECAP_DATA)\n",
                         data.string().c_str());
            return 2;
        }
        const auto model = ft::CandideModel::load(data / "candide3/candide3.wfm");
        const auto face = ft::NormalizedFace::frontal(model);
        const auto lut = ft::BaryLut::build(face);

        // The frame: a real Talking Face frame and its landmarks, else a synthetic render (stated in the
        // output).
        const auto jpg = data / "talking_face/images/franck_00000.jpg";
        const auto pts = data / "talking_face/points/franck_00000.pts";
        cv::Mat frame;
        ft::Pose pose;
        std::string source;
        if (std::filesystem::exists(jpg) && std::filesystem::exists(pts)) {
            frame = facecap::hal::read_luma(jpg);
            const auto lm = ft::read_pts(pts);
            pose = wt::pose_from_eye_corners(model, lm.points.at(27), lm.points.at(32));
            source = "franck_00000";
        } else {
            const cv::Mat tex = wt::smooth_texture(face.width(), face.height(), 1);
            pose = {0, 0, 0, 160, 360, 300};
            ft::ShapedModel shaped(model, std::vector<double>{}, ft::AuSelection{});
            frame = ft::render_synthetic_frame(tex, face, shaped, ft::FaceParams{pose, {}},
                                               wt::noise_image(720, 576, 1));
            source = "synthetic";
        }
        // Base vertices at the frame's pose without rotation (no libm on the way to the integers), then
        // integer similarity transforms and per-vertex jitter from an integer generator: the digest tests the
        // warp only.
        pose.rx = pose.ry = pose.rz = 0;
        const std::vector<std::int32_t> base =
            ft::vertices_to_q16(ft::project_weak(ft::deform_full(model, {}, {}), pose));
        const std::int64_t cx = base[2 * 5], cy = base[2 * 5 + 1];  // nose tip as the centre
        wt::Lcg rng(20240601);
        Fnv scalar_hash, neon_hash;
        std::int64_t outside_total = 0;
        const int n = lut.pixel_count();
        std::vector<std::int32_t> v(base.size());
        std::vector<std::int16_t> out(static_cast<std::size_t>(n)), out_neon(static_cast<std::size_t>(n));
        std::vector<std::uint8_t> valid(static_cast<std::size_t>(n)), valid_neon(static_cast<std::size_t>(n));
        const bool neon = ft::warp_kernel_available(ft::WarpKernel::Neon);
        bool neon_differs = false;
        for (int k = 0; k < poses; ++k) {
            const std::int64_t c = rng.range(60000, 65536), s = rng.range(-12000, 12000);  // ~ +-10 deg, Q16
            const std::int64_t scale = rng.range(52000, 80000);                            // 0.8 .. 1.2, Q16
            const std::int64_t tx = rng.range(-40, 40) * 65536 + rng.range(0, 65535);
            const std::int64_t ty = rng.range(-30, 30) * 65536 + rng.range(0, 65535);
            const std::int64_t far =
                (k % 10 == 9) ? std::int64_t{rng.range(150, 400)} * 65536 : 0;  // off the edge
            for (std::size_t i = 0; i < base.size(); i += 2) {
                const std::int64_t x = base[i] - cx, y = base[i + 1] - cy;
                const std::int64_t rx = ((c * x - s * y) >> 16) * scale >> 16,
                                   ry = ((s * x + c * y) >> 16) * scale >> 16;
                v[i] = static_cast<std::int32_t>(cx + rx + tx + far + rng.range(-98304, 98304));
                v[i + 1] = static_cast<std::int32_t>(cy + ry + ty + rng.range(-98304, 98304));
            }
            const auto r = ft::warp_fixed(frame, v, lut, out.data(), valid.data(), ft::WarpKernel::Scalar);
            if (!r.ok()) {
                std::fprintf(stderr, "warp_digest: %s\n", ft::to_string(r.status));
                return 1;
            }
            outside_total += r.out_of_frame;
            scalar_hash.i32(r.out_of_frame);
            for (std::int16_t o : out) scalar_hash.i32(o);
            scalar_hash.bytes(valid.data(), valid.size());
            if (neon) {
                const auto rn =
                    ft::warp_fixed(frame, v, lut, out_neon.data(), valid_neon.data(), ft::WarpKernel::Neon);
                neon_differs = neon_differs || !rn.ok() || rn.out_of_frame != r.out_of_frame ||
                               out_neon != out || valid_neon != valid;
            }
        }
        if (neon_differs) {
            std::printf("NEON kernel differs from the scalar kernel\n");
            return 1;
        }
        // Same text on every CPU: which kernels ran is not part of the digest.
        std::printf("source %s frame %016" PRIx64 " pixels %d poses %d outside %" PRId64 " warp %016" PRIx64
                    "\n",
                    source.c_str(), frame_hash(frame), n, poses, outside_total, scalar_hash.h);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "warp_digest: %s\n", e.what());
        return 1;
    }
}
