// The ISA of the fixed-point kernels: what this build and CPU offer, and the best of it, decided once.
#include "facecap/tracker/internal/kernels.hpp"

namespace facecap::tracker::internal {

const char* to_string(Isa isa) {
    switch (isa) {
        case Isa::Scalar:
            return "scalar";
        case Isa::Sse2:
            return "sse2";
        case Isa::Avx2:
            return "avx2";
        case Isa::Neon:
            return "neon";
    }
    return "unknown";
}

bool parse_isa(std::string_view name, Isa& out) {
    for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon})
        if (name == to_string(isa)) {
            out = isa;
            return true;
        }
    return false;
}

bool isa_available(Isa isa) {
    switch (isa) {
        case Isa::Scalar:
            return true;
        case Isa::Sse2:
#if defined(__x86_64__)
            return true;
#else
            return false;
#endif
        case Isa::Avx2: {
#if defined(__x86_64__)
            static const bool yes = __builtin_cpu_supports("avx2");
            return yes;
#else
            return false;
#endif
        }
        case Isa::Neon:
#if defined(__aarch64__)
            return true;
#else
            return false;
#endif
    }
    return false;
}

Isa best_isa() {
    static const Isa best = [] {
        for (Isa isa : {Isa::Avx2, Isa::Neon, Isa::Sse2})
            if (isa_available(isa)) return isa;
        return Isa::Scalar;
    }();
    return best;
}

std::vector<Isa> available_isas() {
    std::vector<Isa> out;
    for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon})
        if (isa_available(isa)) out.push_back(isa);
    return out;
}

}  // namespace facecap::tracker::internal
