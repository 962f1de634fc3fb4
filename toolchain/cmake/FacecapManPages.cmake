# Man pages (help2man over each program's --help and --version, with the exit codes of tools/man/) and the bash
# completion, installed with the programs (docs/daemon.md, "Packaging"; facecapd's in the facecap package, facecap's in
# facecap-host); tools/man/<program>-exit-status.h2m holds
# each page's EXIT STATUS, SEE ALSO (and FILES) sections. In a cross build help2man runs the target's program under
# the emulator. Without help2man (toolchain/install-deps.sh installs it) the pages are
# not built and the package carries none.
find_program(FACECAP_HELP2MAN help2man)
set(_man_dir ${CMAKE_BINARY_DIR}/man)

function(facecap_man_page target description include)
  set(_man_include ${CMAKE_SOURCE_DIR}/tools/man/${include})
  set(_page ${_man_dir}/${target}.1)
  set(_run ${_man_dir}/run-${target})
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _emulator)
  file(GENERATE OUTPUT ${_run} CONTENT "#!/bin/sh\nexec ${_emulator} $<TARGET_FILE:${target}> \"$@\"\n"
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  add_custom_command(
    OUTPUT ${_page}
    COMMAND ${FACECAP_HELP2MAN} --no-info --no-discard-stderr
            --name=${description} --include=${_man_include} --output=${_page} ${_run}
    DEPENDS ${target} ${_man_include}
    COMMENT "Man page ${target}.1 (help2man)"
    VERBATIM)
  add_custom_target(man_${target} ALL DEPENDS ${_page})
  # facecapd's page goes with the unit package (component unit), facecap's with facecap-host (component host);
  # OPTIONAL: a tree where the page target was not built packages without it.
  if(target STREQUAL facecapd)
    install(FILES ${_page} DESTINATION share/man/man1 COMPONENT unit OPTIONAL)
  else()
    install(FILES ${_page} DESTINATION share/man/man1 COMPONENT host OPTIONAL)
  endif()
endfunction()

if(FACECAP_HELP2MAN)
  file(MAKE_DIRECTORY ${_man_dir})
  facecap_man_page(facecap "CANDIDE-3 facial tracking host tools (adapt, train, track, eval, replay, pick, enrol, studio)"
                   facecap-exit-status.h2m)
  facecap_man_page(facecapd "marker-less facial capture unit daemon" facecapd-exit-status.h2m)
else()
  message(STATUS "facecap: no help2man, the man pages are not built")
endif()

# One completion script for both programs, installed under each name (bash-completion loads by command name).
install(FILES ${CMAKE_SOURCE_DIR}/tools/completion/facecap.bash DESTINATION share/bash-completion/completions
        RENAME facecapd COMPONENT unit)
install(FILES ${CMAKE_SOURCE_DIR}/tools/completion/facecap.bash DESTINATION share/bash-completion/completions
        RENAME facecap COMPONENT host)
