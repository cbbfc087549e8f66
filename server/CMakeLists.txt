# Raystream render server: libraries by layer (includes point down only:
# util/math < data < render < encode < net < cli) and the `raystream` CLI.

find_package(PkgConfig REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(VTK 9.1 REQUIRED COMPONENTS IOXML IOImage IOLegacy IOGeometry)
# OpenImageIO through pkg-config: its CMake config has packaging bugs on Debian 12.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(libwebsockets CONFIG REQUIRED)

set(SRC ${CMAKE_CURRENT_SOURCE_DIR}/src)

add_library(rs_base STATIC
  src/util/format.cpp
  src/util/args.cpp
  src/util/json_reader.cpp
  src/math/camera.cpp
  src/math/bounding_viewport.cpp)
configure_file(src/util/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/util/version.h @ONLY)
target_include_directories(rs_base PUBLIC ${SRC} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(rs_base PUBLIC glm::glm nlohmann_json::nlohmann_json)
target_compile_definitions(rs_base PUBLIC GLM_FORCE_CXX17 GLM_ENABLE_EXPERIMENTAL)

# VTK stays behind this library: nothing else includes VTK headers.
# tri_mesh.cpp lives here, beside the loader that builds TriMesh: rs_data links rs_vtkio, so
# an object of rs_data that only rs_vtkio needs would not be pulled in on static link lines.
add_library(rs_vtkio STATIC src/data/loaders/vtk_loader.cpp src/data/loaders/surface_loader.cpp
            src/data/tri_mesh.cpp)
find_package(ZLIB REQUIRED)
target_link_libraries(rs_vtkio PUBLIC rs_base TBB::tbb PRIVATE ${VTK_LIBRARIES} ZLIB::ZLIB)
vtk_module_autoinit(TARGETS rs_vtkio MODULES ${VTK_LIBRARIES})

add_library(rs_data STATIC
  src/data/field_data.cpp
  src/data/volume.cpp
  src/data/grid_sample.cpp
  src/data/label_table.cpp
  src/data/tet_mesh.cpp
  src/data/mapped_file.cpp
  src/data/source.cpp
  src/data/data_cache.cpp
  src/data/resample.cpp
  src/data/pyramid.cpp
  src/data/summary.cpp
  src/data/advection.cpp
  src/data/raw_writer.cpp
  src/data/bricked_volume.cpp
  src/data/point_set.cpp
  src/data/loaders/elements.cpp
  src/data/loaders/hdf5_points.cpp
  src/data/loaders/hdf5_volume.cpp
  src/data/loaders/zarr_loader.cpp
  src/data/loaders/raw_loader.cpp
  src/data/generators/generators.cpp)
# ITK (NRRD, MetaImage, DICOM through GDCM), OpenVDB and the TIFF reader (OpenImageIO) stay behind this library, as VTK
# behind rs_vtkio: nothing else includes their headers. A cycle of static libraries with rs_data
# (Volume, FieldData), which CMake repeats on link lines.
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKIONRRD ITKIOMeta ITKIOGDCM ITKGDCM)
# OpenVDB: Debian ships FindOpenVDB.cmake, whose own FindTBB clashes with oneTBB's config;
# the shared library brings its dependencies, so its headers and the library suffice.
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY openvdb REQUIRED)
add_library(rs_formats STATIC src/data/loaders/itk_loader.cpp src/data/loaders/vdb_loader.cpp
            src/data/loaders/tiff_loader.cpp)
target_include_directories(rs_formats SYSTEM PRIVATE ${ITK_INCLUDE_DIRS} ${OPENVDB_INCLUDE_DIR})
target_link_libraries(rs_formats PUBLIC rs_base TBB::tbb PRIVATE ${ITK_LIBRARIES} gdcmCommon ${OPENVDB_LIBRARY} PkgConfig::OIIO)

# HDF5 (Debian's libhdf5-dev, serial C library): point sets and volumes from .h5 files.
# Zarr chunks: Debian's libblosc, libzstd and zlib.
find_package(HDF5 REQUIRED COMPONENTS C)
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
find_package(zstd CONFIG REQUIRED)
target_link_libraries(rs_data PUBLIC rs_base TBB::tbb PRIVATE rs_vtkio rs_formats nlohmann_json::nlohmann_json HDF5::HDF5
                      PkgConfig::BLOSC zstd::libzstd_shared ZLIB::ZLIB)
target_link_libraries(rs_formats PRIVATE rs_data)

# Acceleration structures (thesis ch. 3: implicit kd-trees over grids).
add_library(rs_accel STATIC
  src/accel/accel_cache.cpp
  src/accel/tree_store.cpp
  src/accel/brick_writer.cpp
  src/accel/pyramid_cache.cpp
  src/accel/grid/grid_trees.cpp
  src/accel/tet/tet_accel.cpp
  src/accel/tet/tet_locator.cpp
  src/accel/tet/tet_vector_field.cpp
  src/accel/surface/surface_bvh.cpp)
# Embree 3 (Debian's libembree-dev): the triangle surfaces' BVH and ray kernels.
find_package(embree 3 CONFIG REQUIRED)
target_link_libraries(rs_accel PUBLIC rs_data TBB::tbb ${EMBREE_LIBRARY} PRIVATE zstd::libzstd_shared)
target_include_directories(rs_accel SYSTEM PUBLIC ${EMBREE_INCLUDE_DIRS})

add_library(rs_render STATIC
  src/render/frame.cpp
  src/render/ray_packet.cpp
  src/render/frame_renderer.cpp
  src/render/frame_budget.cpp
  src/render/bricked_renderer.cpp
  src/render/render_modes.cpp
  src/render/scene_json.cpp
  src/render/scene_builder.cpp
  src/render/metrics.cpp
  src/render/slice_image.cpp
  src/render/shading/colormap.cpp
  src/render/kernels/grid/grid_dda_kernels.cpp
  src/render/kernels/grid/grid_factory.cpp
  src/render/kernels/grid/grid_object.cpp
  src/render/kernels/tet/tet_kernels.cpp
  src/render/kernels/tet/tet_object.cpp
  src/render/kernels/surface/surface_renderer.cpp
  src/render/kernels/surface/casting_renderer.cpp
  src/render/kernels/kernel_isa.cpp
  src/render/reference/reference_renderer.cpp
  src/render/reference/reference_tets.cpp
  src/render/reference/reference_surface.cpp
  src/render/reference/reference_slice.cpp
  src/render/kernels/slice/slice_renderer.cpp)
target_link_libraries(rs_render PUBLIC rs_accel rs_data TBB::tbb)

# Runtime CPU dispatch (render/kernels/kernel_isa.h): the kernel sources compiled a second
# time for x86-64-v4 (AVX-512), partially linked into one object, and every symbol of it made
# local but its two entry tables, so no inline function or template instantiated for AVX-512
# can stand in for the baseline's copy at link time. The object must not run code before
# main (no dynamic initializers): that code would run on CPUs without AVX-512.
# Sanitizer and fuzz builds leave it out by default: their instrumentation registers itself
# with constructors, which the AVX-512 object must not have.
if(RAYSTREAM_SANITIZE OR RAYSTREAM_FUZZ)
  set(rs_avx512_default OFF)
else()
  set(rs_avx512_default ON)
endif()
option(RAYSTREAM_AVX512 "Build the AVX-512 kernels beside the baseline's (runtime dispatch)" ${rs_avx512_default})
set(RAYSTREAM_AVX512_ARCH "x86-64-v4" CACHE STRING "-march of the AVX-512 kernels")
if(RAYSTREAM_AVX512)
  set(RS_KERNEL_SOURCES src/render/kernels/grid/grid_dda_kernels.cpp src/render/kernels/grid/grid_factory.cpp
      src/render/kernels/tet/tet_kernels.cpp)
  add_library(rs_kernels_avx512 OBJECT ${RS_KERNEL_SOURCES})
  target_link_libraries(rs_kernels_avx512 PRIVATE rs_accel rs_data TBB::tbb)
  target_compile_options(rs_kernels_avx512 PRIVATE -march=${RAYSTREAM_AVX512_ARCH})
  target_compile_definitions(rs_kernels_avx512 PRIVATE RS_KERNEL_ISA_SUFFIX=avx512 RS_HAVE_AVX512_KERNELS=1)
  set(RS_AVX512_OBJECT ${CMAKE_CURRENT_BINARY_DIR}/rs_kernels_avx512_local.o)
  add_custom_command(
    OUTPUT ${RS_AVX512_OBJECT}
    COMMAND ${CMAKE_COMMAND} -DLINKER=${CMAKE_LINKER} -DOBJCOPY=${CMAKE_OBJCOPY} -DREADELF=${CMAKE_READELF}
            -DOUTPUT=${RS_AVX512_OBJECT} -DENTRIES=rs_grid_kernels_avx512,rs_tet_kernels_avx512
            "-DINPUTS=$<JOIN:$<TARGET_OBJECTS:rs_kernels_avx512>,$<COMMA>>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/isa_object.cmake
    DEPENDS $<TARGET_OBJECTS:rs_kernels_avx512> ${CMAKE_CURRENT_SOURCE_DIR}/cmake/isa_object.cmake
    COMMENT "AVX-512 kernels: one object, only its entry tables global")
  set_source_files_properties(${RS_AVX512_OBJECT} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
  target_sources(rs_render PRIVATE ${RS_AVX512_OBJECT})
  # -DRAYSTREAM_AVX512_ARCH=x86-64-v3 checks the dispatch (the local object, the entry tables,
  # RAYSTREAM_ISA=avx512) on a CPU without AVX-512: the "avx512" path then runs AVX2 code.
  set(rs_isa_defs RS_HAVE_AVX512_KERNELS=1)
  if(NOT RAYSTREAM_AVX512_ARCH STREQUAL "x86-64-v4")
    list(APPEND rs_isa_defs RS_AVX512_KERNELS_ANY_CPU=1)
  endif()
  set_source_files_properties(src/render/kernels/kernel_isa.cpp PROPERTIES COMPILE_DEFINITIONS "${rs_isa_defs}")
endif()

pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
find_package(zstd CONFIG REQUIRED)

# OpenImageIO, libjpeg-turbo, zlib and zstd stay behind this library.
add_library(rs_encode STATIC src/encode/image_io.cpp src/encode/tile_codec.cpp src/encode/depth_bound.cpp
            src/encode/particle_message.cpp src/encode/slice_message.cpp)
target_link_libraries(rs_encode PUBLIC rs_render
  PRIVATE PkgConfig::OIIO PkgConfig::TURBOJPEG ZLIB::ZLIB zstd::libzstd_shared)

# libwebsockets stays behind net/.
add_library(rs_net STATIC
  src/net/library_versions.cpp
  src/net/server_config.cpp
  src/net/data_access.cpp
  src/net/metrics.cpp
  src/net/requests.cpp
  src/net/replies.cpp
  src/net/playback.cpp
  src/net/session.cpp
  src/net/session_playback.cpp
  src/net/session_replies.cpp
  src/net/session_pick.cpp
  src/net/scheduler.cpp
  src/net/server.cpp)
target_link_libraries(rs_net PUBLIC rs_encode Threads::Threads PRIVATE websockets_shared)

add_executable(raystream
  src/cli/main.cpp
  src/cli/cmd_info.cpp
  src/cli/cmd_modes.cpp
  src/cli/cmd_render.cpp
  src/cli/cmd_bench.cpp
  src/cli/cmd_serve.cpp
  src/cli/cmd_bench_encode.cpp
  src/cli/cmd_advect.cpp
  src/cli/cmd_convert.cpp
  src/cli/cli_util.cpp)
target_link_libraries(raystream PRIVATE rs_render rs_encode rs_net)

if(BUILD_TESTING AND NOT RAYSTREAM_NO_UNIT_TESTS)
  add_subdirectory(tests)
endif()
