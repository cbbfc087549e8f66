find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# One test binary per layer; every TEST becomes a ctest case, labelled `unit` (ctest -L
# unit); render_tests' comparisons with the reference renderer are labelled `accuracy`.
function(raystream_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE rs_render rs_encode GTest::gtest_main)
  if(NOT name STREQUAL "render_tests")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS unit)
  endif()
endfunction()

raystream_test(math_tests
  math/camera_test.cpp
  math/bounding_viewport_test.cpp
  math/simd_test.cpp)

raystream_test(data_tests
  data/volume_test.cpp
  data/generators_test.cpp
  data/loaders_test.cpp
  data/summary_test.cpp
  data/advection_test.cpp
  data/point_set_test.cpp)
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(data_tests PRIVATE HDF5::HDF5)  # the tests write their HDF5 files

raystream_test(render_tests
  render/grid_kernels_test.cpp)
target_sources(render_tests PRIVATE
  render/iso_cubic_test.cpp
  render/grid_dda_test.cpp
  render/frame_renderer_test.cpp
  render/reference_test.cpp
  render/metrics_test.cpp)
target_sources(render_tests PRIVATE render/scene_json_test.cpp render/render_modes_test.cpp render/grid_tree_kernels_test.cpp
  render/tet_kernels_test.cpp render/grid_volume_test.cpp)
target_sources(render_tests PRIVATE render/screen_interpolation_test.cpp render/frame_budget_test.cpp)
# Out-of-core volumes (issue 19): the bricked layout and its renderer against one grid.
target_sources(render_tests PRIVATE render/bricked_test.cpp)
# Triangle surfaces (issue 18): Embree against the double reference, with their hard cases.
target_sources(render_tests PRIVATE render/surface_kernels_test.cpp render/slice_test.cpp render/colormap_test.cpp render/oriented_test.cpp)
# Numerical-stability hard cases (issue 8): fast paths against the reference on the inputs
# where float arithmetic breaks first. Small data and viewports: they run in every CI run.
target_sources(render_tests PRIVATE render/hard_cases_grid_test.cpp render/hard_cases_tet_test.cpp)
# Runtime CPU dispatch (issue 17): the whole render suite a second time on the AVX-512 path,
# as "avx512.<suite>.<test>"; on CPUs without AVX-512 every case reports skipped
# (render/kernel_isa_test.cpp).
target_sources(render_tests PRIVATE render/kernel_isa_test.cpp)
# Accuracy: the hard cases and every test against the reference renderer (by name).
set(RAYSTREAM_ACCURACY_TESTS "HardCases*:*Reference*")
gtest_discover_tests(render_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${RAYSTREAM_ACCURACY_TESTS}"
                     PROPERTIES TIMEOUT 300 LABELS unit)
gtest_discover_tests(render_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${RAYSTREAM_ACCURACY_TESTS}"
                     PROPERTIES TIMEOUT 300 LABELS accuracy)
if(RAYSTREAM_AVX512)
  gtest_discover_tests(render_tests TEST_PREFIX "avx512." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300 ENVIRONMENT RAYSTREAM_ISA=avx512 LABELS avx512
                                  SKIP_REGULAR_EXPRESSION "the AVX-512 path is not run")
endif()

raystream_test(encode_tests encode/image_io_test.cpp encode/tile_codec_test.cpp encode/proto_vectors_test.cpp
  encode/depth_bound_test.cpp)

raystream_test(accel_tests
  accel/grid_trees_test.cpp
  accel/tree_traversal_test.cpp
  accel/pyramid_test.cpp
  accel/tree_store_test.cpp
  accel/tet_vector_field_test.cpp)

# net/ without sockets: request parsing, and sessions driven on one thread.
raystream_test(net_tests net/requests_test.cpp net/session_test.cpp net/particle_message_test.cpp)
target_link_libraries(net_tests PRIVATE rs_net)

# The tile test vectors of proto/vectors/tiles (regenerated and compared by proto.vectors).
add_executable(make_proto_vectors tools/make_proto_vectors.cpp)
target_link_libraries(make_proto_vectors PRIVATE rs_encode)
target_compile_definitions(encode_tests PRIVATE RAYSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 MAKE_PROTO_VECTORS="$<TARGET_FILE:make_proto_vectors>")
add_dependencies(encode_tests make_proto_vectors)

# The NRRD, MetaImage and OpenVDB samples of the format tests (tests/cli/test_formats.py),
# written by ITK's and OpenVDB's own writers.
add_executable(make_native_samples tools/make_native_samples.cpp)
target_include_directories(make_native_samples SYSTEM PRIVATE ${ITK_INCLUDE_DIRS} ${OPENVDB_INCLUDE_DIR})
target_link_libraries(make_native_samples PRIVATE ${ITK_LIBRARIES} ${OPENVDB_LIBRARY} nlohmann_json::nlohmann_json TBB::tbb)
