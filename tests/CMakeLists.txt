# Tests that cross components: the CLI on real data (tests/cli), proto/ schemas against
# the parser (tests/proto). Later: integration (server + scripted clients), browser
# end-to-end, accuracy, load tests.
#
# Python tests run with Debian's interpreter so that the Debian packages the setup
# installs (python3-jsonschema, ...) are importable whatever python3 is first in PATH.
find_program(RAYSTREAM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RAYSTREAM_PYTHON)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(RAYSTREAM_PYTHON ${Python3_EXECUTABLE})
endif()

function(raystream_py_test name dir module)
  add_test(NAME ${name} COMMAND ${RAYSTREAM_PYTHON} -m unittest -v ${module}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "RAYSTREAM_BIN=$<TARGET_FILE:raystream>;RAYSTREAM_ROOT=${PROJECT_SOURCE_DIR}"
    TIMEOUT 600)
endfunction()

foreach(suite Info Render Bench BenchEncode CameraPaths BadInput)
  raystream_py_test(cli.${suite} cli test_cli.${suite})
endforeach()
raystream_py_test(proto.schemas proto test_schemas)
raystream_py_test(proto.vectors proto test_vectors)
foreach(suite DefaultServer RestrictedServer Lifecycle)
  raystream_py_test(server.${suite} integration test_server.${suite})
endforeach()
