cmake_minimum_required(VERSION 3.25)
# One version for the CLI, /healthz, the welcome message and the web client, with the
# session protocol's version beside it: version.json (semantic versioning, CHANGELOG.md).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/version.json RAYSTREAM_VERSION_JSON)
string(JSON RAYSTREAM_VERSION GET ${RAYSTREAM_VERSION_JSON} version)
string(JSON RAYSTREAM_PROTOCOL_VERSION GET ${RAYSTREAM_VERSION_JSON} protocol)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS version.json)
project(raystream VERSION ${RAYSTREAM_VERSION} LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# SIMD baseline: x86-64-v3 (AVX2 + FMA + BMI2), no runtime dispatch. Every kernel is
# compiled once for this level; a CPU without AVX2 cannot run the binary.
set(RAYSTREAM_ARCH "x86-64-v3" CACHE STRING "-march value for all targets")
# Sanitizer builds (./setup.sh sanitize | tsan): ON or "address" = AddressSanitizer +
# UndefinedBehaviorSanitizer (any UB report fails), "thread" = ThreadSanitizer.
set(RAYSTREAM_SANITIZE "" CACHE STRING "Sanitizers: ON / address (ASan + UBSan), thread (TSan), or empty")

add_compile_options(-march=${RAYSTREAM_ARCH} -Wall -Wextra -Wno-unused-parameter)
if(RAYSTREAM_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=thread)
elseif(RAYSTREAM_SANITIZE STREQUAL "address" OR RAYSTREAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# Fuzz build (./setup.sh fuzz, clang only): every library instrumented for libFuzzer with
# ASan + UBSan; builds the server libraries and tests/fuzz only.
option(RAYSTREAM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
if(RAYSTREAM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RAYSTREAM_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(BUILD_TESTING "Build the tests" ON)
if(BUILD_TESTING)
  enable_testing()
endif()
if(RAYSTREAM_FUZZ)
  enable_testing()
  set(RAYSTREAM_NO_UNIT_TESTS ON)
  add_subdirectory(server)
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(server)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
