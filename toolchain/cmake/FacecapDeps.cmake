# Locates facecap's third-party libraries the same way natively and in the aarch64 cross build.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

# Eigen is header-only and architecture independent.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Debian's libopencv-core-dev / libopencv-imgproc-dev ship no .pc and no CMake config: find them by hand.
find_path(FACECAP_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
# cvconfig.h and friends are per-architecture under the multiarch include directory.
find_path(FACECAP_OPENCV_ARCH_INCLUDE_DIR opencv2/cvconfig.h
          PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/opencv4 NO_DEFAULT_PATH)
find_library(FACECAP_OPENCV_CORE_LIB opencv_core REQUIRED)
find_library(FACECAP_OPENCV_IMGPROC_LIB opencv_imgproc REQUIRED)
add_library(facecap_opencv INTERFACE)
target_include_directories(facecap_opencv SYSTEM INTERFACE ${FACECAP_OPENCV_INCLUDE_DIR})
if(FACECAP_OPENCV_ARCH_INCLUDE_DIR)
  target_include_directories(facecap_opencv SYSTEM INTERFACE ${FACECAP_OPENCV_ARCH_INCLUDE_DIR})
endif()
target_link_libraries(facecap_opencv INTERFACE ${FACECAP_OPENCV_IMGPROC_LIB} ${FACECAP_OPENCV_CORE_LIB})
add_library(facecap::opencv ALIAS facecap_opencv)

# pkg-config libraries (the aarch64 toolchain file points PKG_CONFIG_LIBDIR at the arm64 .pc files).
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(LIBGPIODCXX REQUIRED IMPORTED_TARGET libgpiodcxx)
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
pkg_check_modules(LIBTURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# yaml-cpp: board files. Debian 12's libyaml-cpp-dev is not multiarch-installable beside the native one,
# so the cross build takes the (architecture-independent) headers from the native -dev package and the
# arm64 runtime library libyaml-cpp0.7 by its soname.
find_path(FACECAP_YAML_CPP_INCLUDE_DIR yaml-cpp/yaml.h REQUIRED)
find_library(FACECAP_YAML_CPP_LIB NAMES yaml-cpp libyaml-cpp.so.0.8 libyaml-cpp.so.0.7 REQUIRED)
add_library(facecap_yaml_cpp INTERFACE)
target_include_directories(facecap_yaml_cpp SYSTEM INTERFACE ${FACECAP_YAML_CPP_INCLUDE_DIR})
target_link_libraries(facecap_yaml_cpp INTERFACE ${FACECAP_YAML_CPP_LIB})
add_library(facecap::yaml_cpp ALIAS facecap_yaml_cpp)

# zlib: CRC-32 of model bundles.
find_package(ZLIB REQUIRED)

find_package(CLI11 CONFIG REQUIRED)

if(FACECAP_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
endif()
if(FACECAP_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
endif()
