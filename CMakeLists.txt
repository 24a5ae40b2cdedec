cmake_minimum_required(VERSION 3.25)
project(lsproj VERSION 0.4.0 LANGUAGES CXX)

# Least-squares projection of points onto point clouds: library, CLI, tests, benchmarks.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(LSPROJ_BUILD_TESTS "Build the doctest suites" ON)
option(LSPROJ_BUILD_PERF "Build the benchmarks in perf/" ON)
option(LSPROJ_SIMD "Vectorise the weight/moment kernels with xsimd (OFF: the scalar loops)" ON)
option(LSPROJ_PYTHON "Build the Python module in python/ (pybind11, numpy; Debian pybind11-dev python3-numpy)" ON)
option(LSPROJ_CAD "STEP and IGES output of surface through OpenCASCADE (Debian libocct-data-exchange-dev)" ON)
option(LSPROJ_REQUIRE_CAD "Fail the configuration when OpenCASCADE is missing (the README's commands and CI set it)" OFF)
option(LSPROJ_FUZZ "Build the libFuzzer harnesses in tests/fuzz/ (clang; ASan and UBSan; no tests, benchmarks or CLI)" OFF)
set(LSPROJ_ARCH "" CACHE STRING "Target instruction set passed as -march= (e.g. x86-64-v3, native); empty: the compiler's default")

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nanoflann REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(pugixml REQUIRED)
if(LSPROJ_SIMD)
  find_package(xsimd REQUIRED)
endif()
if(LSPROJ_ARCH)
  add_compile_options(-march=${LSPROJ_ARCH})
endif()
if(LSPROJ_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LSPROJ_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  set(LSPROJ_BUILD_TESTS OFF)
  set(LSPROJ_BUILD_PERF OFF)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The kernels once per instruction set (kernels/*_isa.cpp), chosen at run time: on x86-64
# the baseline, AVX2 and AVX-512, all without contracted multiply-adds so that they agree bit for bit.
set(LSPROJ_KERNEL_OBJECTS "")
function(lsproj_kernel_isa name)
  add_library(lsproj_kernels_${name} OBJECT kernels/weights_isa.cpp kernels/far_field_isa.cpp kernels/fit_sums_isa.cpp)
  target_compile_definitions(lsproj_kernels_${name} PRIVATE LSPROJ_ISA_NAME=${name} $<$<BOOL:${LSPROJ_SIMD}>:LSPROJ_SIMD=1>)
  target_compile_options(lsproj_kernels_${name} PRIVATE -ffp-contract=off -Wall -Wextra -Wpedantic ${ARGN})
  target_include_directories(lsproj_kernels_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(LSPROJ_SIMD)
    target_include_directories(lsproj_kernels_${name} PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
  endif()
  set_target_properties(lsproj_kernels_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  list(APPEND LSPROJ_KERNEL_OBJECTS $<TARGET_OBJECTS:lsproj_kernels_${name}>)
  set(LSPROJ_KERNEL_OBJECTS "${LSPROJ_KERNEL_OBJECTS}" PARENT_SCOPE)
endfunction()
lsproj_kernel_isa(baseline)
set(LSPROJ_X86_ISAS OFF)
if(LSPROJ_SIMD AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(LSPROJ_X86_ISAS ON)
  lsproj_kernel_isa(avx2 -mavx2)
  lsproj_kernel_isa(avx512 -mavx512f -Wno-maybe-uninitialized)  # GCC 12's _mm512_min_pd reads an undefined register on purpose
endif()

add_library(lsproj
  kernels/weights.cpp
  ${LSPROJ_KERNEL_OBJECTS}
  core/cloud.cpp
  core/params.cpp
  core/errors.cpp
  core/bspline.cpp
  engine/params.cpp
  engine/fit.cpp
  engine/lsp.cpp
  engine/index.cpp
  engine/point_normals.cpp
  engine/out_of_core/temp_storage.cpp
  engine/out_of_core/out_of_core_index.cpp
  engine/out_of_core/input_order.cpp
  engine/index_files.cpp
  engine/fast_path/fast_lsp.cpp
  engine/fast_path/pass_one.cpp
  engine/fast_path/single_leaves.cpp
  engine/fast_path/block_plan.cpp
  engine/fast_path/s2_ball.cpp
  engine/select.cpp
  engine/fast_path/far_field.cpp
  engine/spacing.cpp
  engine/auto_params.cpp
  engine/memory.cpp
  engine/scheduler.cpp
  ops/thin.cpp
  ops/thin_out_of_core.cpp
  ops/project_out_of_core.cpp
  ops/plan.cpp
  ops/normals.cpp
  ops/register.cpp
  ops/curve.cpp
  ops/contour.cpp
  ops/surface/boundary.cpp
  ops/surface/closest.cpp
  ops/surface/least_squares.cpp
  ops/surface/fit_surface.cpp
  ops/synthetic.cpp
  ops/operations.cpp
  ops/params_json.cpp
  ops/param_options.cpp
  ops/info.cpp
  ops/jobs/context.cpp
  ops/jobs/report.cpp
  ops/jobs/stages.cpp
  ops/jobs/thin_file.cpp
  ops/jobs/project_file.cpp
  ops/jobs/normals_file.cpp
  ops/jobs/translate_file.cpp
  ops/jobs/cluster.cpp
  ops/jobs/curve_file.cpp
  ops/jobs/contour_file.cpp
  ops/jobs/surface_file.cpp
  ops/jobs/register_file.cpp
  io/atomic_file.cpp
  io/byte_reader.cpp
  io/text.cpp
  io/ply.cpp
  io/xyz.cpp
  io/las.cpp
  io/e57.cpp
  io/laz/laz.cpp
  io/laz/codec.cpp
  io/laz/items.cpp
  io/laz/layered.cpp
  io/format.cpp
  io/transform.cpp
  io/image.cpp
  io/bspline.cpp
  io/cad.cpp
  io/mesh.cpp
  io/file.cpp
)
add_library(lsproj::lsproj ALIAS lsproj)
# Public headers under include/lsproj/ (the only ones installed); the tree's internals are visible to
# the targets built here (CLI, tests, benchmarks) but not to installed consumers.
configure_file(include/lsproj/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/lsproj/version.hpp @ONLY)
target_include_directories(lsproj PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lsproj
  PUBLIC Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json TBB::tbb nanoflann::nanoflann PNG::PNG pugixml::pugixml)
target_compile_options(lsproj PRIVATE -Wall -Wextra -Wpedantic)
# STEP and IGES (io/cad.hpp): OpenCASCADE's translators where found, else calls that say how to enable them.
set(LSPROJ_WITH_CAD OFF)
if(LSPROJ_CAD AND NOT LSPROJ_FUZZ)
  find_package(OpenCASCADE CONFIG QUIET)
  if(OpenCASCADE_FOUND)
    set(LSPROJ_WITH_CAD ON)
  endif()
endif()
if(LSPROJ_REQUIRE_CAD AND NOT LSPROJ_WITH_CAD)
  message(FATAL_ERROR "OpenCASCADE not found: apt-get install libocct-data-exchange-dev libocct-modeling-algorithms-dev")
endif()
if(LSPROJ_WITH_CAD)
  # Its own object library: OpenCASCADE's headers are seen by this one file only.
  add_library(lsproj_cad OBJECT io/cad_occt.cpp)
  target_include_directories(lsproj_cad PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_BINARY_DIR}/include
                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(lsproj_cad SYSTEM PRIVATE ${OpenCASCADE_INCLUDE_DIR})
  target_link_libraries(lsproj_cad PRIVATE Eigen3::Eigen)
  target_compile_options(lsproj_cad PRIVATE -Wall -Wextra)
  set_target_properties(lsproj_cad PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(lsproj PRIVATE $<TARGET_OBJECTS:lsproj_cad>)
  target_link_libraries(lsproj PRIVATE TKSTEP TKIGES TKXSBase TKTopAlgo TKBRep TKGeomBase TKG3d TKMath TKernel)
  message(STATUS "cad: STEP and IGES through OpenCASCADE ${OpenCASCADE_VERSION}")
else()
  target_sources(lsproj PRIVATE io/cad_none.cpp)
  message(STATUS "cad: OpenCASCADE not used: no STEP or IGES output")
endif()
if(LSPROJ_SIMD)
  # Header-only; its imported target drags in xtl, which the kernels do not use.
  target_include_directories(lsproj PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(lsproj PRIVATE LSPROJ_SIMD=1)
endif()
if(LSPROJ_X86_ISAS)
  target_compile_definitions(lsproj PRIVATE LSPROJ_X86_ISAS=1)
endif()
set_target_properties(lsproj PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The command line as a library too, so the tests drive it in-process.
find_package(CLI11 REQUIRED)
file(GLOB LSPROJ_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM LSPROJ_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
add_library(lsproj_cli_lib STATIC ${LSPROJ_CLI_SOURCES})
target_link_libraries(lsproj_cli_lib PUBLIC lsproj PRIVATE TBB::tbb nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(lsproj_cli_lib PRIVATE -Wall -Wextra -Wpedantic)
add_executable(lsproj_cli cli/main.cpp)
set_target_properties(lsproj_cli PROPERTIES OUTPUT_NAME lsproj)
target_link_libraries(lsproj_cli PRIVATE lsproj_cli_lib)

# lsproj(1), generated from the CLI's help by help2man (a Debian package) and installed with it.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/lsproj.1
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/man-page.sh $<TARGET_FILE:lsproj_cli> ${CMAKE_CURRENT_BINARY_DIR}/lsproj.1
    DEPENDS lsproj_cli ${CMAKE_CURRENT_SOURCE_DIR}/scripts/man-page.sh
    COMMENT "Generating the lsproj(1) man page")
  add_custom_target(lsproj_man ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/lsproj.1)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lsproj.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
  message(STATUS "help2man not found: no man page")
endif()

if(LSPROJ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LSPROJ_BUILD_PERF)
  add_subdirectory(perf)
endif()
if(LSPROJ_PYTHON AND NOT LSPROJ_FUZZ)
  # Debian's python3, whose numpy and pytest come from apt, rather than another one first in PATH.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG)
  if(Python3_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
    message(STATUS "python: module for Python ${Python3_VERSION}, installed into ${LSPROJ_PYTHON_INSTALL_DIR}")
  else()
    message(WARNING "python: pybind11 or the Python headers not found: no Python module (apt-get install pybind11-dev python3-dev python3-numpy)")
  endif()
endif()
if(LSPROJ_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Installation: the public headers (include/lsproj/ and the generated version header), the library,
# the CLI and a find_package(lsproj) config. Internals are not installed.
install(TARGETS lsproj EXPORT lsprojTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS lsproj_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/lsproj/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/lsproj FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/lsproj/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/lsproj)
include(CMakePackageConfigHelpers)
install(EXPORT lsprojTargets NAMESPACE lsproj:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lsproj)
configure_package_config_file(cmake/lsprojConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/lsprojConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lsproj)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lsprojConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lsprojConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/lsprojConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lsproj)
