// The instruction sets of the fixed-point tracker's kernels: chosen once per process (best_isa()), or picked
// by argument (tests, the bench and the lab compare them). Every ISA's kernels give the same integers.
#pragma once

#include <string_view>
#include <vector>

namespace facecap::tracker::internal {

// Scalar: portable C++. Sse2: x86-64 baseline. Avx2: x86-64 CPUs with AVX2 (tested once at run time).
// Neon: aarch64.
enum class Isa { Scalar, Sse2, Avx2, Neon };

const char* to_string(Isa isa);
// "scalar", "sse2", "avx2", "neon"; false for anything else.
bool parse_isa(std::string_view name, Isa& out);
// Compiled for this target and supported by this CPU.
bool isa_available(Isa isa);
// The best available ISA (Avx2 > Sse2 on x86-64, Neon on aarch64, else Scalar), decided once.
Isa best_isa();
// Every available ISA, Scalar first.
std::vector<Isa> available_isas();

}  // namespace facecap::tracker::internal
