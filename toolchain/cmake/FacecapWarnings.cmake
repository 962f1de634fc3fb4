# Project-wide compile options: strict warnings on project code, deterministic floating point.

# aarch64 GCC contracts a*b+c into FMA by default; forbid it everywhere so float results match x86-64.
add_compile_options(-ffp-contract=off)

if(FACECAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(FACECAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FACECAP_FUZZ needs clang (libFuzzer): use the fuzz preset")
  endif()
  # Coverage instrumentation for libFuzzer in every library; the targets link -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Applied to every target built from project sources (not to third-party headers, which are SYSTEM).
function(facecap_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wshadow -Wnon-virtual-dtor
                                           -Wno-error=deprecated-declarations)
  if(FACECAP_SANITIZE)
    # GCC 12 reports false maybe-uninitialized warnings inside libstdc++ (std::regex, std::function)
    # when ASan instrumentation is on; the same code is clean in every other build.
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()
