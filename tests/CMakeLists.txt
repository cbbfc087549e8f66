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

foreach(suite Info Render Bench BenchEncode CameraPaths BadInput TetMeshes)
  raystream_py_test(cli.${suite} cli test_cli.${suite})
endforeach()
raystream_py_test(cli.Dispatch cli test_dispatch.Dispatch)
raystream_py_test(proto.schemas proto test_schemas)
raystream_py_test(proto.vectors proto test_vectors)
foreach(suite DefaultServer RestrictedServer Faults Overload Lifecycle)
  raystream_py_test(server.${suite} integration test_server.${suite})
endforeach()
raystream_py_test(server.BadInput integration test_bad_input)
foreach(suite Tls Isolation)
  raystream_py_test(server.${suite} integration test_security.${suite})
endforeach()
# Release basics: every version text agrees with version.json; THIRD_PARTY.md is current.
raystream_py_test(release.versions release test_versions)
raystream_py_test(release.third_party release test_third_party)
# The short load run (tests/load/load.py is the full generator): about 35 s.
raystream_py_test(load.short load test_load)

# The browser client: unit tests (vitest, Node) and end-to-end tests (Playwright driving
# Debian's headless Chromium against a real server). ./setup.sh installs and builds web/.
find_program(RAYSTREAM_NPM npm)
if(RAYSTREAM_NPM)
  add_test(NAME web.unit COMMAND ${RAYSTREAM_NPM} test --silent WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  add_test(NAME web.e2e COMMAND ${RAYSTREAM_NPM} run --silent e2e WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  set_tests_properties(web.unit PROPERTIES TIMEOUT 300)
  # Serial: software WebGL and the server share the two cores with nothing else.
  set_tests_properties(web.e2e PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE ENVIRONMENT
    "RAYSTREAM_E2E_REQUIRED=1;RAYSTREAM_BIN=$<TARGET_FILE:raystream>;RAYSTREAM_ROOT=${PROJECT_SOURCE_DIR};RAYSTREAM_ARTIFACTS=${CMAKE_BINARY_DIR}/artifacts/browser")
else()
  add_test(NAME web.npm_missing COMMAND ${CMAKE_COMMAND} -E false)
  message(WARNING "npm not found: the web client's tests cannot run (./setup.sh test installs Node.js)")
endif()
