# Tests of the host CLI in tools/.
add_test(NAME tools.cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/cli_work)
set_tests_properties(tools.cli_end_to_end PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                     SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
# pick + enrol (issue 10) with the generic IMM bundle (the generic_model artefact, built with the enrolment tests).
if(FACECAP_GENERIC_MODEL)
  add_test(NAME tools.pick_enrol
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_enrol_cli.sh $<TARGET_FILE:facecap> ${FACECAP_GENERIC_MODEL}
                   ${CMAKE_CURRENT_BINARY_DIR}/enrol_work)
  set_tests_properties(tools.pick_enrol PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                       SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
endif()
