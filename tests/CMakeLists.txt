find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch's main is Catch's whole implementation (about 20 s to compile): once, for every suite.
add_library(btfkit_catch_main OBJECT catch_main.cpp)
target_link_libraries(btfkit_catch_main PUBLIC Catch2::Catch2)

# Tests tagged [heavy] render dozens of full-size simulated photos to measure accuracy against the
# truth (tone curves, the accuracy sets, light and camera calibration to their acceptance figures).
# The AddressSanitizer tree does not register them: the release tree runs them, and their code
# runs instrumented in the smaller tests of the same stages; there they were a quarter of the
# sanitized suite's time (docs/fuzzing.md).
set(btfkit_test_spec "")
if(BTFKIT_SANITIZE STREQUAL "address")
  set(btfkit_test_spec TEST_SPEC "~[heavy]~[.]")  # and not the hidden ones, as without a spec
endif()

# One test executable per module, sources mirroring the module folders; tests/support/ holds
# header-only helpers. catch.hpp is precompiled once per suite: every test file includes it.
function(btfkit_test_suite name)
  cmake_parse_arguments(T "RUNS_BINARY" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_executable(test_${name} ${sources})
  target_link_libraries(test_${name} PRIVATE ${T_DEPS} btfkit_catch_main Catch2::Catch2)
  target_precompile_headers(test_${name} PRIVATE <catch2/catch.hpp>)
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_${name} PRIVATE BTFKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Suites that run the btfkit command need it built first; the others build without it.
  if(T_RUNS_BINARY)
    target_compile_definitions(test_${name} PRIVATE BTFKIT_BINARY="$<TARGET_FILE:btfkit>")
    add_dependencies(test_${name} btfkit)
  endif()
  # --warn NoTests: a test that matches nothing fails (a name CMake split would otherwise pass
  # without running).
  catch_discover_tests(test_${name} ${btfkit_test_spec} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests)
endfunction()

btfkit_test_suite(core DEPS btfkit_core)
btfkit_test_suite(truth DEPS btfkit_truth btfkit_core)
btfkit_test_suite(input DEPS btfkit_input btfkit_model btfkit_core PkgConfig::LIBZIP)
btfkit_test_suite(sim DEPS btfkit_sim btfkit_core)
btfkit_test_suite(model DEPS btfkit_model btfkit_sim btfkit_core)
btfkit_test_suite(rectify DEPS btfkit_rectify btfkit_sim btfkit_core)
btfkit_test_suite(calibration DEPS btfkit_calibration btfkit_sim btfkit_core)
btfkit_test_suite(render DEPS btfkit_render btfkit_model btfkit_sim btfkit_core)
btfkit_test_suite(acquisition DEPS btfkit_acquisition btfkit_core)
# Opt-in tests against real devices (hidden from the discovery above, tag [.device]): each exits
# with 77 when its environment variable is unset, which CTest shows as a skip
# (tests/support/hardware_skip.hpp).
foreach(device_test IN ITEMS
        "a real V4L2 device delivers a fresh frame (set BTFKIT_V4L2_DEVICE to run)"
        "libgpiod backend toggles the real line named by BTFKIT_GPIO_CHIP and BTFKIT_GPIO_LINE")
  add_test(NAME "acquisition: ${device_test}" COMMAND test_acquisition "${device_test}")
  set_tests_properties("acquisition: ${device_test}" PROPERTIES SKIP_RETURN_CODE 77)
endforeach()
# btfkit_model: the CLI tests recompute what the command prints from the files it wrote; libzip:
# they write Bonn zips (tests/support/zip_writer.hpp).
btfkit_test_suite(cli RUNS_BINARY DEPS btfkit_model btfkit_truth btfkit_core nlohmann_json::nlohmann_json PkgConfig::LIBZIP)
# Opt-in: the demo's report page in Chromium (tests/cli/test_report.cpp), a skip unless
# BTFKIT_REPORT_PAGE names it.
add_test(NAME "cli: the demo's report page loads in Chromium (set BTFKIT_REPORT_PAGE to run)"
         COMMAND test_cli "the demo's report page loads in Chromium (set BTFKIT_REPORT_PAGE to run)")
set_tests_properties("cli: the demo's report page loads in Chromium (set BTFKIT_REPORT_PAGE to run)"
                     PROPERTIES SKIP_RETURN_CODE 77)
# The MPI build (tests/cli/test_mpi.cpp) runs where btfkit-mpi is built; elsewhere a test says why
# it did not run (CTest shows it as skipped).
if(TARGET btfkit-mpi)
  target_compile_definitions(test_cli PRIVATE BTFKIT_MPI_BINARY="$<TARGET_FILE:btfkit-mpi>"
                                              BTFKIT_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_cli btfkit-mpi)
else()
  add_test(NAME "cli: mpirun -np 2 and -np 3 build the model of one process (skipped: no btfkit-mpi in this tree)"
           COMMAND sh -c "echo 'btfkit-mpi is not built here: MPI (Debian libopenmpi-dev, openmpi-bin) was not found, or BTFKIT_MPI is OFF (the sanitizer trees)'; exit 77")
  set_tests_properties("cli: mpirun -np 2 and -np 3 build the model of one process (skipped: no btfkit-mpi in this tree)"
                       PROPERTIES SKIP_RETURN_CODE 77)
endif()

# catch_discover_tests passes test names through CMake lists: a name with ';' or '[' would be
# split or merged (and, without --warn NoTests above, its halves would pass without running).
# Test names here use neither.
