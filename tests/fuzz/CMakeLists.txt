# libFuzzer targets (docs/fuzzing.md), built when BTFKIT_FUZZ is on (clang; scripts/sanitize.sh
# turns it on). Each target also runs as a CTest test: its seed corpus, then mutations for
# BTFKIT_FUZZ_SECONDS; new inputs go to the build tree, never into tests/fuzz/corpus/, and an
# input that fails to findings/ there (run the target on it to see the failure again).
set(BTFKIT_FUZZ_SECONDS 20 CACHE STRING "How long each fuzz target runs under CTest, seconds")
# A fixed seed, so that CI explores the same mutations each run and a finding in it is a finding
# of the change; 0 is a new random seed each run (scripts/fuzz.sh explores with those).
set(BTFKIT_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed of the CTest runs (0: random)")

function(btfkit_fuzz_target name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${F_DEPS})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(found ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${found} ${CMAKE_CURRENT_BINARY_DIR}/findings)
  # -rss_limit_mb: an input that makes btfkit allocate past 2 GiB is a finding (the limits of
  # docs/limits.md are meant to stop that long before). -timeout: one input may take 10 s.
  add_test(NAME "fuzz: ${name}"
           COMMAND fuzz_${name} -max_total_time=${BTFKIT_FUZZ_SECONDS} -seed=${BTFKIT_FUZZ_SEED} -rss_limit_mb=2048 -timeout=10
                   -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/findings/${name}-
                   ${found} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
endfunction()

btfkit_fuzz_target(model_file DEPS btfkit_model btfkit_core)
btfkit_fuzz_target(json_readers DEPS btfkit_rectify btfkit_sim btfkit_acquisition btfkit_truth btfkit_core)
btfkit_fuzz_target(image_decode DEPS btfkit_core)
btfkit_fuzz_target(zip_archive DEPS btfkit_input btfkit_core)
btfkit_fuzz_target(ubo_btf DEPS btfkit_input btfkit_model btfkit_core)
