# The headless-Chromium test of `facecap studio` (host only; needs node, tests/studio/node_modules and
# /usr/bin/chromium, installed by toolchain/install-deps.sh).
if(FACECAP_HAVE_STUDIO AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME tools.studio_browser
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(tools.studio_browser PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:" TIMEOUT 900)
endif()
