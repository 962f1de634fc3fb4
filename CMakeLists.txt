# facecap: marker-less facial motion tracker for a head-mounted capture unit.
cmake_minimum_required(VERSION 3.25)
project(facecap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Every executable in one folder, so a cross build's test can find its native twin by name.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FACECAP_BUILD_TESTS "Build the unit and integration tests" ON)
option(FACECAP_BUILD_BENCH "Build the facecap_bench benchmark executable" ON)
option(FACECAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

# Real data lives outside the repository; tests that need it skip when it is absent.
if(NOT DEFINED FACECAP_DATA OR FACECAP_DATA STREQUAL "")
  if(DEFINED ENV{FACECAP_DATA} AND NOT "$ENV{FACECAP_DATA}" STREQUAL "")
    set(_facecap_data_default "$ENV{FACECAP_DATA}")
  else()
    set(_facecap_data_default "${CMAKE_SOURCE_DIR}/../shared/data")
  endif()
  get_filename_component(_facecap_data_default "${_facecap_data_default}" ABSOLUTE)
  set(FACECAP_DATA "${_facecap_data_default}" CACHE PATH "Folder with candide3/, talking_face/, imm_face_db/")
endif()
get_filename_component(FACECAP_EVAL "${FACECAP_DATA}/../eval" ABSOLUTE)
message(STATUS "facecap: FACECAP_DATA = ${FACECAP_DATA}")

include(toolchain/cmake/FacecapDeps.cmake)
include(toolchain/cmake/FacecapWarnings.cmake)

add_subdirectory(common)
add_subdirectory(tracker)
add_subdirectory(hal)
add_subdirectory(board)
add_subdirectory(firmware_app)
add_subdirectory(tools)
include(toolchain/cmake/FacecapManPages.cmake)

if(FACECAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FACECAP_BUILD_BENCH)
  add_subdirectory(tests/bench)
endif()
