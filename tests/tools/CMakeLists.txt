# Tests of the host CLI in tools/.
add_test(NAME tools.cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:facecap> ${CMAKE_CURRENT_BINARY_DIR}/cli_work)
set_tests_properties(tools.cli_end_to_end PROPERTIES LABELS "data" ENVIRONMENT "FACECAP_DATA=${FACECAP_DATA}"
                     SKIP_REGULAR_EXPRESSION "SKIPPED:" FAIL_REGULAR_EXPRESSION "FAIL:")
