# libFuzzer targets (clang only; ./setup.sh fuzz or the short runs of ./setup.sh test):
# the message parser / session protocol, one target per file loader and one for the point
# set readers (CSV, .vtp, HDF5). Everything in
# this build is compiled with -fsanitize=fuzzer-no-link,address,undefined (top level).
set(FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(fuzz_message fuzz_message.cpp)
target_link_libraries(fuzz_message PRIVATE rs_net)

foreach(format nifti vtk raw surface zarr itk vdb)
  string(TOUPPER ${format} FORMAT)
  add_executable(fuzz_${format} fuzz_loader.cpp)
  target_compile_definitions(fuzz_${format} PRIVATE RS_FUZZ_FORMAT_${FORMAT}=1)
  target_link_libraries(fuzz_${format} PRIVATE rs_data)
endforeach()

# Out-of-core volumes: a bricked sidecar and its level files, read and drawn (rs_net: the renderer).
add_executable(fuzz_bricks fuzz_bricks.cpp)
target_link_libraries(fuzz_bricks PRIVATE rs_net)

add_executable(fuzz_points fuzz_points.cpp)
target_link_libraries(fuzz_points PRIVATE rs_data)
# HDF5 point files: long runs only (fuzz_points.cpp says why), no short run in the suite.
add_executable(fuzz_hdf5 fuzz_points.cpp)
target_compile_definitions(fuzz_hdf5 PRIVATE RS_FUZZ_POINTS_HDF5=1)
target_link_libraries(fuzz_hdf5 PRIVATE rs_data)

set(RAYSTREAM_FUZZ_TARGETS fuzz_message fuzz_nifti fuzz_vtk fuzz_raw fuzz_surface fuzz_points fuzz_zarr fuzz_itk fuzz_bricks)
# OpenVDB reads a grid's tree with the sizes the file gives (vdb_loader.cpp checks the header,
# metadata and descriptors first, not the payload): long runs only, like HDF5.
set(RAYSTREAM_FUZZ_LONG_ONLY fuzz_hdf5 fuzz_vdb)
foreach(t ${RAYSTREAM_FUZZ_TARGETS} ${RAYSTREAM_FUZZ_LONG_ONLY})
  target_include_directories(${t} PRIVATE ${FUZZ_DIR})
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzz_all DEPENDS ${RAYSTREAM_FUZZ_TARGETS} ${RAYSTREAM_FUZZ_LONG_ONLY})

# Short runs in the test suite: every target from its seed corpus (fresh work corpus, fixed
# seed) for a fixed number of inputs, about 10-20 s each on the 2-core machine. The long
# runs are ./setup.sh fuzz [SECONDS].
set(RAYSTREAM_FUZZ_RUNS_message 1500)
set(RAYSTREAM_FUZZ_RUNS_vtk 5000)
set(RAYSTREAM_FUZZ_RUNS_nifti 8000)
set(RAYSTREAM_FUZZ_RUNS_raw 20000)
set(RAYSTREAM_FUZZ_RUNS_surface 5000)
set(RAYSTREAM_FUZZ_RUNS_points 6000)
set(RAYSTREAM_FUZZ_RUNS_zarr 20000)
set(RAYSTREAM_FUZZ_RUNS_itk 5000)
set(RAYSTREAM_FUZZ_RUNS_bricks 3000)
foreach(t ${RAYSTREAM_FUZZ_TARGETS})
  string(REPLACE "fuzz_" "" name ${t})
  add_test(NAME fuzz.${name}
           COMMAND ${FUZZ_DIR}/run_fuzz.sh $<TARGET_FILE:${t}> ${name} ${CMAKE_BINARY_DIR}/fuzz-short
                   -runs=${RAYSTREAM_FUZZ_RUNS_${name}} -seed=1)
  set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 600 LABELS fuzz ENVIRONMENT "FUZZ_FRESH=1")
endforeach()
