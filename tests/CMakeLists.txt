# Tests that cross components: the CLI on real data (tests/cli). Later: integration
# (server + scripted clients), browser end-to-end, accuracy, load tests.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

foreach(suite Info Render CameraPaths BadInput)
  add_test(NAME cli.${suite}
           COMMAND ${Python3_EXECUTABLE} -m unittest -v test_cli.${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  set_tests_properties(cli.${suite} PROPERTIES
    ENVIRONMENT "RAYSTREAM_BIN=$<TARGET_FILE:raystream>;RAYSTREAM_ROOT=${PROJECT_SOURCE_DIR}"
    TIMEOUT 600)
endforeach()
