// Pieces shared by the deterministic weak-perspective and pinhole projections of the fixed-point path.
#pragma once

#include <Eigen/Core>

#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/internal/det_math.hpp"

namespace facecap::tracker::internal {

// The rows of M Rx Ry Rz with M = diag(1, -1, -1), written out, from the deterministic sine and cosine of the
// parameter vector's angles (degrees, p[0..2]).
struct DetRotation {
    double r00, r01, r02, r10, r11, r12, r20, r21, r22;
};

inline DetRotation det_mirrored_rotation(const Eigen::VectorXd& p) {
    double sx, cx, sy, cy, sz, cz;
    det_sincos_deg(p[0], sx, cx);
    det_sincos_deg(p[1], sy, cy);
    det_sincos_deg(p[2], sz, cz);
    return {cy * cz,
            -cy * sz,
            sy,
            -(sx * sy * cz + cx * sz),
            -(-sx * sy * sz + cx * cz),
            -(-sx * cy),
            -(sx * sz - cx * sy * cz),
            -(sx * cz + cx * sy * sz),
            -(cx * cy)};
}

// Model vertex i deformed by the parameter vector's AUs (base + sum alpha_a A_a, summed in AU order).
inline void det_deformed_vertex(const ShapedModel& shaped, const Eigen::VectorXd& p, int i, double& x,
                                double& y, double& z) {
    const Eigen::Matrix3Xd& base = shaped.base();
    x = base(0, i), y = base(1, i), z = base(2, i);
    const int k = static_cast<int>(p.size()) - FaceParams::kPoseDims;
    for (int a = 0; a < k; ++a) {
        const double al = p[FaceParams::kPoseDims + a];
        const Eigen::Matrix3Xd& col = shaped.au_column(a);
        x += al * col(0, i);
        y += al * col(1, i);
        z += al * col(2, i);
    }
}

}  // namespace facecap::tracker::internal
