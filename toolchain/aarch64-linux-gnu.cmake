# Cross toolchain: Debian's aarch64-linux-gnu GCC against the arm64 multiarch libraries, tests run under qemu.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

# Pi 4 / CM4 class by default; cortex-a76 (Pi 5) as an option.
set(FACECAP_AARCH64_CPU "cortex-a72" CACHE STRING "Target CPU for -mcpu (cortex-a72 or cortex-a76)")
set_property(CACHE FACECAP_AARCH64_CPU PROPERTY STRINGS cortex-a72 cortex-a76)
set(CMAKE_C_FLAGS_INIT "-mcpu=${FACECAP_AARCH64_CPU}")
set(CMAKE_CXX_FLAGS_INIT "-mcpu=${FACECAP_AARCH64_CPU}")

# Debian multiarch: arm64 libraries live in /usr/lib/aarch64-linux-gnu beside the host's.
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu /usr)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_IGNORE_PATH /usr/lib/x86_64-linux-gnu /usr/lib/x86_64-linux-gnu/cmake /usr/include/x86_64-linux-gnu)

# FACECAP_PKG_CONFIG_PREPEND: pkg-config folders searched first (the trixie stage's unpacked arm64
# libcamera-dev, which cannot be installed beside the amd64 one: toolchain/trixie-unpack-libcamera.sh).
set(_facecap_pc "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
# try_compile re-reads this file in the same process: it gets the variable too, or it would reset the
# environment below without it.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES FACECAP_PKG_CONFIG_PREPEND)
if(FACECAP_PKG_CONFIG_PREPEND)
  set(_facecap_pc "${FACECAP_PKG_CONFIG_PREPEND}:${_facecap_pc}")
  # Its libraries sit outside the find roots above: let their absolute paths be found as they are.
  list(APPEND CMAKE_FIND_ROOT_PATH /)
endif()
set(ENV{PKG_CONFIG_LIBDIR} "${_facecap_pc}")
set(ENV{PKG_CONFIG_PATH} "")

# Never pass -L /usr/aarch64-linux-gnu: with it every thread start hangs under qemu-user.
find_program(FACECAP_QEMU_AARCH64 qemu-aarch64-static REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR "${FACECAP_QEMU_AARCH64};-cpu;${FACECAP_AARCH64_CPU}")
