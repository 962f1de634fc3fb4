# Installation and the two Debian packages (cpack -G DEB; docs/daemon.md, "Packaging"):
#   facecap       (component unit): facecapd, the board files, the systemd unit, the udev rule, the service user.
#                 Never a host-only library (the package test checks every binary's NEEDED entries).
#   facecap-host  (component host): the `facecap` CLI (train, track, eval, replay, studio where built).
# Relative destinations are under /usr. No model is shipped: models trained on the research data stay off the
# packages; /var/lib/facecap/models is created empty. Depends come from dpkg-shlibdeps (the arm64 cross build
# finds the :arm64 libraries through multiarch), plus what no binary links: libcamera-ipa (libcamera loads its
# IPA modules at run time) and systemd (the service; postinst's systemd-sysusers makes its user).
set(_pkg ${CMAKE_CURRENT_SOURCE_DIR}/packaging)

install(TARGETS facecapd RUNTIME DESTINATION bin COMPONENT unit)
# The host CLI is defined later (tools/): install it from the top directory.
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL install TARGETS facecap RUNTIME DESTINATION bin COMPONENT host)
install(PROGRAMS ${_pkg}/facecap-select-board DESTINATION sbin COMPONENT unit)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/board/boards/ DESTINATION share/facecap/boards COMPONENT unit
        FILES_MATCHING PATTERN "*.yaml")
# /etc/facecap/board.yaml is not in the package: postinst links it to the board of this Pi (facecap-select-board).
install(FILES ${_pkg}/facecapd.default DESTINATION /etc/default RENAME facecapd COMPONENT unit)
install(FILES ${_pkg}/facecap.sysusers DESTINATION lib/sysusers.d RENAME facecap.conf COMPONENT unit)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/systemd/facecapd.service DESTINATION /lib/systemd/system COMPONENT unit)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/systemd/60-facecap.rules DESTINATION lib/udev/rules.d COMPONENT unit)
install(DIRECTORY DESTINATION /var/lib/facecap/models COMPONENT unit)
install(DIRECTORY DESTINATION /var/lib/facecap/sessions COMPONENT unit)
install(FILES ${CMAKE_SOURCE_DIR}/docs/daemon.md ${CMAKE_SOURCE_DIR}/docs/protocol.md ${CMAKE_SOURCE_DIR}/docs/sessions.md
              ${CMAKE_SOURCE_DIR}/docs/hal.md
        DESTINATION share/doc/facecap COMPONENT unit)
# Every package's own copyright and changelog.gz (Debian policy 12.5, 12.7).
set(_changelog_gz ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_pkg}/changelog)
execute_process(COMMAND gzip -9nc ${_pkg}/changelog OUTPUT_FILE ${_changelog_gz} COMMAND_ERROR_IS_FATAL ANY)
foreach(_c unit host)
  set(_doc share/doc/facecap)
  if(_c STREQUAL host)
    set(_doc share/doc/facecap-host)
  endif()
  install(FILES ${_pkg}/copyright ${_changelog_gz} DESTINATION ${_doc} COMPONENT ${_c})
endforeach()

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(FACECAP_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(FACECAP_DEB_ARCH amd64)
else()
  set(FACECAP_DEB_ARCH ${CMAKE_SYSTEM_PROCESSOR})
endif()
set(FACECAP_DEB_ARCH ${FACECAP_DEB_ARCH} CACHE INTERNAL "Debian architecture of the packages (tests check it)")
# The Debian release the libraries come from (12 bookworm, 13 trixie; a cross build uses the build machine's
# multiarch libraries, so its release): part of the version, so each release's packages are told apart.
cmake_host_system_information(RESULT _deb_release QUERY DISTRIB_VERSION_ID)
set(FACECAP_DEB_REVISION "1~deb${_deb_release}" CACHE STRING "Debian revision of the packages (VERSION-REVISION)")

set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "facecap")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_VENDOR "facecap")
set(CPACK_PACKAGE_CONTACT "facecap maintainers <facecap@localhost>")
set(CPACK_PACKAGE_DIRECTORY "${CMAKE_BINARY_DIR}/packages")
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL unit host)
# Each package's description: its first line is the synopsis (no CPACK_PACKAGE_DESCRIPTION_SUMMARY, which CPack
# would put in front of both).
set(CPACK_COMPONENT_UNIT_DESCRIPTION "marker-less facial motion capture unit daemon (facecapd)
facecapd runs a head-mounted capture unit: camera, face tracker, crash-safe
session recorder, button and LED, and the downstream streams (Modbus TCP/RTU,
UDP). It runs as the system user facecap (groups video, gpio, dialout) under a
hardened systemd unit.")
set(CPACK_COMPONENT_HOST_DESCRIPTION "marker-less facial motion capture host tools (facecap)
The facecap command line: adapt, train, track, eval, replay, pick and enrol
(and the browser studio where it is built), for the models and recorded
sessions of the facecap capture unit.")
set(CPACK_DEBIAN_UNIT_PACKAGE_NAME "facecap")
set(CPACK_DEBIAN_HOST_PACKAGE_NAME "facecap-host")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE "${FACECAP_DEB_REVISION}")
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${FACECAP_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION "video")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_UNIT_PACKAGE_DEPENDS "libcamera-ipa, systemd")
set(CPACK_DEBIAN_UNIT_PACKAGE_CONTROL_EXTRA
    "${_pkg}/postinst;${_pkg}/prerm;${_pkg}/postrm;${_pkg}/conffiles")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_STRIP_FILES ON)
include(CPack)
