# Tests: unit tests per library, data tests on ../shared data, integration tests; labelled for ctest.
#   unit  - fast, no data files            data - needs FACECAP_DATA
#   slow  - long data runs (native only)    qemu - the subset also run as ARM code (every bit-exactness test)
#   trixie - only on Debian 13 (libcamera's virtual camera)
#   platform - code that differs with the platform's library versions; bitexact - fixed-point digests
#   (these two are what the trixie stage runs again as arm64 code under qemu)

add_library(facecap_testmain STATIC common/test_data.cpp)
target_include_directories(facecap_testmain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(facecap_testmain PUBLIC GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(facecap_testmain PUBLIC FACECAP_DATA_DEFAULT="${FACECAP_DATA}"
                                                   FACECAP_EVAL_DEFAULT="${FACECAP_EVAL}"
                                                   FACECAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
facecap_warnings(facecap_testmain)

# facecap_test_needs(LABELS TARGET...): the targets the tests of those labels run. Each label gets a target
# tests_<label> that builds them (and nothing else), so a stage builds only what its tests need:
# `cmake --build B --target tests_unit tests_trixie`.
function(facecap_test_needs labels)
  foreach(label IN LISTS labels)
    set_property(GLOBAL APPEND PROPERTY FACECAP_TESTS_NEED_${label} ${ARGN})
  endforeach()
endfunction()

# facecap_add_test(NAME SOURCES ... LIBS ... LABELS ...)
function(facecap_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  facecap_test_needs("${T_LABELS}" ${name})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE facecap_testmain ${T_LIBS})
  facecap_warnings(${name})
  gtest_discover_tests(${name}
    DISCOVERY_MODE PRE_TEST
    DISCOVERY_TIMEOUT 120
    TEST_LIST ${name}_TESTS)
  # gtest_discover_tests cannot pass a list-valued LABELS property: label the discovered tests from a
  # second include file, read by ctest after the discovery script has defined ${name}_TESTS.
  set(_labels_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  file(WRITE "${_labels_file}"
       "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${T_LABELS}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_labels_file}")
endfunction()

# Native build whose executables a cross build's bit-exactness tests compare against.
set(FACECAP_HOST_BUILD_DIR "${CMAKE_SOURCE_DIR}/build/host-asan" CACHE PATH
    "Native build tree used by the aarch64 bit-exactness tests")

# facecap_add_bitexact_test(NAME TARGET ARGS ...): TARGET is a program that prints a digest of its
# fixed-point results. Natively the test checks the program is deterministic (two runs, same output);
# in a cross build it runs the ARM binary under qemu and the native twin from FACECAP_HOST_BUILD_DIR in
# the same test and requires identical output (no stored golden file).
function(facecap_add_bitexact_test name target)
  if(CMAKE_CROSSCOMPILING)
    add_test(NAME ${name}
             COMMAND ${CMAKE_SOURCE_DIR}/toolchain/compare-digests.sh
                     "${FACECAP_HOST_BUILD_DIR}/bin/${target}" ${FACECAP_QEMU_AARCH64} -cpu ${FACECAP_AARCH64_CPU}
                     -- $<TARGET_FILE:${target}> ${ARGN})
  else()
    add_test(NAME ${name}
             COMMAND ${CMAKE_SOURCE_DIR}/toolchain/compare-digests.sh "$<TARGET_FILE:${target}>" -- $<TARGET_FILE:${target}> ${ARGN})
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "unit;data;qemu;bitexact" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}")
  facecap_test_needs("unit;data;qemu;bitexact" ${target})
endfunction()

# Tests of common/ (vocabulary types every part may use).
facecap_add_test(test_common
  SOURCES common/test_timecode.cpp
  LIBS facecap::common
  LABELS "unit;qemu")

add_subdirectory(tracker)
add_subdirectory(hal)
add_subdirectory(board)
add_subdirectory(firmware_app)
add_subdirectory(tools)
add_subdirectory(studio)

# tests_<label>: every target the tests of a label run (facecap_test_needs).
foreach(label unit data qemu slow trixie platform bitexact)
  get_property(_needs GLOBAL PROPERTY FACECAP_TESTS_NEED_${label})
  list(REMOVE_DUPLICATES _needs)
  add_custom_target(tests_${label})
  if(_needs)
    add_dependencies(tests_${label} ${_needs})
  endif()
endforeach()

# The arm64 test binaries must really be ARM code (checked on the ELF header by `file`).
if(CMAKE_CROSSCOMPILING)
  add_test(NAME cross.binaries_are_aarch64
           COMMAND sh -c "file -b \"$<TARGET_FILE:test_tracker_model>\" | grep -q 'ARM aarch64'")
  set_tests_properties(cross.binaries_are_aarch64 PROPERTIES LABELS "unit;qemu")
endif()
