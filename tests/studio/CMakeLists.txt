# The headless-Chromium test of `facecap studio` (host only; needs node, tests/studio/node_modules and
# /usr/bin/chromium, installed by toolchain/install-deps.sh).
if(FACECAP_HAVE_STUDIO AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME tools.studio_browser
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(tools.studio_browser PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:" TIMEOUT 900)
endif()
# Reviewing a tracked take (issue 21 item 8): a take tracked with the generic IMM bundle (the generic_model
# artefact) corrected, added to the training set and retrained.
if(FACECAP_HAVE_STUDIO AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME tools.studio_take_browser
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --test take.test.mjs $<TARGET_FILE:facecap>
                   ${CMAKE_CURRENT_BINARY_DIR}/take_work "${FACECAP_GENERIC_MODEL}")
  set_tests_properties(tools.studio_take_browser PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:" TIMEOUT 900)
  if(FACECAP_GENERIC_MODEL)
    facecap_test_needs("data" facecap generic_model)
  endif()
endif()
