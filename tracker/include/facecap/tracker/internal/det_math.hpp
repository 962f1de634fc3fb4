// Deterministic sine and cosine from IEEE basic operations only, so results do not depend on a CPU's libm.
#pragma once

#include <cmath>

namespace facecap::tracker::internal {

// sin and cos of an angle in degrees. Range reduction by fmod (exact in IEEE arithmetic) to an octant, then
// Taylor polynomials to degree 17/16 on |x| <= pi/4: error below 1e-16, and identical bits on x86-64 and
// aarch64 as long as the build forbids contraction into FMA (-ffp-contract=off, set project-wide).
inline void det_sincos_deg(double deg, double& s, double& c) {
    double a = std::fmod(deg, 360.0);  // exact
    if (a < 0) a += 360.0;
    // Octant index and the remainder in [-45, 45] degrees.
    int q = static_cast<int>((a + 45.0) / 90.0);
    double r = a - 90.0 * q;  // exact for the magnitudes involved
    q &= 3;
    const double x = r * (3.14159265358979323846 / 180.0);
    const double x2 = x * x;
    double sp = 1.0 / 355687428096000.0;  // 1/17!
    sp = sp * x2 * -1.0 + 1.0 / 1307674368000.0;
    sp = sp * x2 * -1.0 + 1.0 / 6227020800.0;
    sp = sp * x2 * -1.0 + 1.0 / 39916800.0;
    sp = sp * x2 * -1.0 + 1.0 / 362880.0;
    sp = sp * x2 * -1.0 + 1.0 / 5040.0;
    sp = sp * x2 * -1.0 + 1.0 / 120.0;
    sp = sp * x2 * -1.0 + 1.0 / 6.0;
    sp = sp * x2 * -1.0 + 1.0;
    const double sn = x * sp;
    double cp = 1.0 / 20922789888000.0;  // 1/16!
    cp = cp * x2 * -1.0 + 1.0 / 87178291200.0;
    cp = cp * x2 * -1.0 + 1.0 / 479001600.0;
    cp = cp * x2 * -1.0 + 1.0 / 3628800.0;
    cp = cp * x2 * -1.0 + 1.0 / 40320.0;
    cp = cp * x2 * -1.0 + 1.0 / 720.0;
    cp = cp * x2 * -1.0 + 1.0 / 24.0;
    cp = cp * x2 * -1.0 + 1.0 / 2.0;
    cp = cp * x2 * -1.0 + 1.0;
    const double cs = cp;
    switch (q) {
        case 0: s = sn, c = cs; break;
        case 1: s = cs, c = -sn; break;
        case 2: s = -sn, c = -cs; break;
        default: s = -cs, c = sn; break;
    }
}

}  // namespace facecap::tracker::internal
