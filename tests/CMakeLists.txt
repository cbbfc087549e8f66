# Tests that cross components: the CLI on real data (tests/cli), proto/ schemas and
# vectors (tests/proto), the server over real sockets (tests/integration), release checks,
# the short load run, and the browser client's unit and end-to-end tests (web/).
# Every test has a ctest label (ctest -L LABEL): unit, integration, e2e, load, fuzz (the
# fuzz build, tests/fuzz) or accuracy (server/tests); README.md, "Tests", says which is what.
#
# Python tests run with Debian's interpreter so that the Debian packages the setup
# installs (python3-jsonschema, ...) are importable whatever python3 is first in PATH.
find_program(RAYSTREAM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RAYSTREAM_PYTHON)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(RAYSTREAM_PYTHON ${Python3_EXECUTABLE})
endif()

# The Python package (proto/python, importable as `raystream`) is installed into a virtual
# environment in the build tree that also sees Debian's packages (NumPy, websockets, Pillow,
# jsonschema: PEP 668 keeps pip out of the system interpreter); every Python test runs with
# it, so the suite uses the package as a user installs it. Reinstalled when its sources change.
set(RAYSTREAM_SYSTEM_PYTHON ${RAYSTREAM_PYTHON})
set(RAYSTREAM_PYENV ${CMAKE_BINARY_DIR}/pyenv)
file(GLOB RAYSTREAM_PY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/python/raystream/*.py)
add_custom_command(
  OUTPUT ${RAYSTREAM_PYENV}/installed.stamp
  COMMAND ${RAYSTREAM_SYSTEM_PYTHON} -m venv --system-site-packages ${RAYSTREAM_PYENV}
  COMMAND ${RAYSTREAM_PYENV}/bin/python3 -m pip install --no-deps --no-build-isolation --no-index --quiet
          --force-reinstall ${PROJECT_SOURCE_DIR}/proto/python
  COMMAND ${CMAKE_COMMAND} -E touch ${RAYSTREAM_PYENV}/installed.stamp
  DEPENDS ${RAYSTREAM_PY_SOURCES} ${PROJECT_SOURCE_DIR}/proto/python/pyproject.toml
  COMMENT "Installing the raystream Python package into build/pyenv")
add_custom_target(python_package ALL DEPENDS ${RAYSTREAM_PYENV}/installed.stamp)
set(RAYSTREAM_PYTHON ${RAYSTREAM_PYENV}/bin/python3)

function(raystream_py_test name label dir module)
  add_test(NAME ${name} COMMAND ${RAYSTREAM_PYTHON} -m unittest -v ${module}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "RAYSTREAM_BIN=$<TARGET_FILE:raystream>;RAYSTREAM_ROOT=${PROJECT_SOURCE_DIR}"
    TIMEOUT 600 LABELS ${label})
endfunction()

foreach(suite Info Render Bench BenchEncode CameraPaths BadInput TetMeshes RealMeshAccuracy SurfaceFiles Advect)
  raystream_py_test(cli.${suite} integration cli test_cli.${suite})
endforeach()
raystream_py_test(cli.Dispatch integration cli test_dispatch.Dispatch)
# The format readers (issue 19): samples written by h5py, zarr, tifffile, pydicom and by ITK's and
# OpenVDB's writers (make_native_samples).
foreach(suite Readers BadFiles StoredTrees OutOfCore)
  raystream_py_test(cli.Formats.${suite} integration cli test_formats.${suite})
  set_property(TEST cli.Formats.${suite} APPEND PROPERTY ENVIRONMENT "RAYSTREAM_NATIVE_SAMPLES=$<TARGET_FILE:make_native_samples>")
endforeach()
raystream_py_test(proto.schemas unit proto test_schemas)
raystream_py_test(proto.vectors unit proto test_vectors)
# The schema enum and the page's module of render modes are generated from the C++ table
# (server/src/render/render_modes.h): stale copies fail here.
add_test(NAME proto.render_modes COMMAND ${RAYSTREAM_PYTHON} ${PROJECT_SOURCE_DIR}/proto/generate_render_modes.py
         --check --bin $<TARGET_FILE:raystream>)
set_tests_properties(proto.render_modes PROPERTIES TIMEOUT 60 LABELS unit)
foreach(suite DefaultServer RestrictedServer Faults Overload Lifecycle SurfaceScenes Tracers TetTracers Particles Pick Slices ColorsAndLights
              BuildProgress OutOfCore)
  raystream_py_test(server.${suite} integration integration test_server.${suite})
endforeach()
raystream_py_test(server.BadInput integration integration test_bad_input)
raystream_py_test(server.Conformance integration integration test_conformance)
foreach(suite Tls Isolation)
  raystream_py_test(server.${suite} integration integration test_security.${suite})
endforeach()
# Release basics: every version text agrees with version.json; THIRD_PARTY.md is current.
raystream_py_test(release.versions unit release test_versions)
# The installed Python package against a real server (proto/python).
raystream_py_test(python.package integration python test_package)
raystream_py_test(release.third_party unit release test_third_party)
# The short load run (tests/load/load.py is the full generator): about 35 s.
raystream_py_test(load.short load load test_load)

# The browser client: unit tests (vitest, Node) and end-to-end tests (Playwright driving
# Debian's headless Chromium against a real server). ./setup.sh installs and builds web/.
find_program(RAYSTREAM_NPM npm)
if(RAYSTREAM_NPM)
  add_test(NAME web.unit COMMAND ${RAYSTREAM_NPM} test --silent WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  add_test(NAME web.e2e COMMAND ${RAYSTREAM_NPM} run --silent e2e WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  set_tests_properties(web.unit PROPERTIES TIMEOUT 300 LABELS unit)
  # Serial: software WebGL and the server share the two cores with nothing else.
  set_tests_properties(web.e2e PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE LABELS e2e ENVIRONMENT
    "RAYSTREAM_E2E_REQUIRED=1;RAYSTREAM_BIN=$<TARGET_FILE:raystream>;RAYSTREAM_ROOT=${PROJECT_SOURCE_DIR};RAYSTREAM_ARTIFACTS=${CMAKE_BINARY_DIR}/artifacts/browser")
else()
  add_test(NAME web.npm_missing COMMAND ${CMAKE_COMMAND} -E false)
  set_tests_properties(web.npm_missing PROPERTIES LABELS "unit;e2e")
  message(WARNING "npm not found: the web client's tests cannot run (./setup.sh test installs Node.js)")
endif()
