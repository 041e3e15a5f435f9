cmake_minimum_required(VERSION 3.25)
project(btfkit VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the simulator and the model builder are numeric kernels.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(BTFKIT_WERROR "Treat warnings as errors (on in CI)" OFF)
option(BTFKIT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(BTFKIT_BUILD_BENCH "Build the benchmarks" ON)

set(BTFKIT_SANITIZE "" CACHE STRING
    "address: AddressSanitizer + UndefinedBehaviorSanitizer; thread: ThreadSanitizer; empty: none (scripts/sanitize.sh)")
option(BTFKIT_FUZZ "libFuzzer targets in tests/fuzz/ (clang; with BTFKIT_SANITIZE; docs/fuzzing.md)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(BTFKIT_WERROR)
  add_compile_options(-Werror)
endif()
if(BTFKIT_SANITIZE STREQUAL "address")
  # Any undefined behaviour is an error (no recovery), so a test that meets it fails.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(BTFKIT_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(BTFKIT_SANITIZE)  # not empty, OFF or another of CMake's false values
  message(FATAL_ERROR "BTFKIT_SANITIZE is '${BTFKIT_SANITIZE}': it takes address, thread or nothing")
endif()
if(BTFKIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT BTFKIT_SANITIZE STREQUAL "address")
    message(FATAL_ERROR "BTFKIT_FUZZ needs clang (CXX=clang++) and BTFKIT_SANITIZE=address: scripts/sanitize.sh sets both")
  endif()
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenImageIO REQUIRED)
find_package(OpenEXR 3 REQUIRED)  # OpenEXRCore: the fast EXR path (core/exr_decode)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(apriltag REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d videoio)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)
# The model's large products (model/blas.hpp): Debian's OpenBLAS, kernels chosen at run time.
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)

# One static library per module; the include root is the repository root, so
# code says #include "core/direction.hpp".
function(btfkit_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_library(btfkit_${name} STATIC ${sources})
  target_include_directories(btfkit_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(btfkit_${name} PUBLIC ${M_DEPS})
endfunction()

# apriltag: the table of tag families (core/tag_families) that rectify/ detects and sim/ draws.
btfkit_module(core DEPS Eigen3::Eigen OpenImageIO::OpenImageIO OpenEXR::OpenEXRCore nlohmann_json::nlohmann_json
                        OpenSSL::Crypto ZLIB::ZLIB apriltag::apriltag Threads::Threads)
# The simulator's ground truth beside a session (truth/): written by sim/, compared with by
# rectify/ and calibration/, so below all three.
btfkit_module(truth DEPS btfkit_core)
# The V4L2 camera uses the kernel's ioctls directly (linux/videodev2.h); see docs/camera-v4l2.md.
btfkit_module(acquisition DEPS btfkit_core PkgConfig::GPIOD Threads::Threads)
btfkit_module(model DEPS btfkit_core Eigen3::Eigen PkgConfig::OPENBLAS)
btfkit_module(rectify DEPS btfkit_truth btfkit_core apriltag::apriltag Ceres::ceres opencv_core opencv_imgproc)
# OpenCV: the chessboard detector and calibrateCamera, the independent answer beside btfkit's.
# What a model is built from: rectified sets (rectify/), Bonn folders, zips (libzip) and UBO2014
# .btf files, as the model's data tensor (model/). Its own module: model/ may not depend on rectify/.
btfkit_module(input DEPS btfkit_model btfkit_rectify btfkit_core PkgConfig::LIBZIP)
btfkit_module(calibration DEPS btfkit_rectify btfkit_truth btfkit_core Ceres::ceres opencv_core opencv_imgproc opencv_calib3d)
# Rendering a model onto geometry and the report page (which reads rectified sets); OpenCV only
# for the video file.
btfkit_module(render DEPS btfkit_model btfkit_rectify btfkit_core opencv_core opencv_videoio Threads::Threads)
btfkit_module(sim DEPS btfkit_acquisition btfkit_truth btfkit_core apriltag::apriltag apriltag::apriltag-utils)
if(BTFKIT_SANITIZE STREQUAL "address")
  # The simulator's inner loops (per sample: the lens, the scene's rays, the height field, the
  # blur) read no outside input, and instrumented they were most of the sanitized suite's time
  # (docs/fuzzing.md): they are built without the sanitizers (and the fuzzers' coverage); the
  # release suite checks them against closed forms, and ThreadSanitizer their threads.
  set_source_files_properties(sim/render.cpp sim/scene.cpp sim/material.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
endif()
if(BTFKIT_FUZZ)
  # libFuzzer's coverage only where the fuzz targets read (tests/fuzz/): the core, model, input,
  # truth and acquisition modules and the readers of the others. Everywhere it only slowed the sanitized
  # suite (a light-calibration test took 107 s with it, 66 s without).
  foreach(module core model input truth acquisition)
    target_compile_options(btfkit_${module} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
  set_property(SOURCE rectify/rectified_set.cpp sim/sim_config.cpp sim/calibration_config.cpp sim/calibration_truth.cpp
               APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()

# The commands, compiled once for both executables: btfkit (one process) and btfkit-mpi (the same
# commands, `build` split across the processes of mpirun; cli/distribution.hpp).
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/cli/distribution_single.cpp)
add_library(btfkit_cli OBJECT ${cli_sources})
target_link_libraries(btfkit_cli PUBLIC btfkit_render btfkit_calibration btfkit_input btfkit_model btfkit_rectify btfkit_sim btfkit_acquisition btfkit_truth btfkit_core CLI11::CLI11)
# Every command includes CLI11 and most nlohmann/json, both header-only and slow to parse.
target_precompile_headers(btfkit_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
add_executable(btfkit cli/distribution_single.cpp)
target_link_libraries(btfkit PRIVATE btfkit_cli)
# Open MPI from Debian (libopenmpi-dev): btfkit-mpi, when it is there (docs/model-performance.md).
option(BTFKIT_MPI "Build btfkit-mpi when MPI is found" ON)
if(BTFKIT_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_executable(btfkit-mpi cli/mpi/distribution_mpi.cpp)
    target_link_libraries(btfkit-mpi PRIVATE btfkit_cli MPI::MPI_CXX)
  else()
    message(STATUS "MPI not found: btfkit-mpi is not built (Debian: libopenmpi-dev openmpi-bin)")
  endif()
endif()

if(BTFKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  if(BTFKIT_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
endif()
if(BTFKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
