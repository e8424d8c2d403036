# One fuzz target per input parser (docs/fuzzing.md). Each defines
# LLVMFuzzerTestOneInput; with KERF_FUZZ=ON (the `fuzz` preset: clang,
# -fsanitize=fuzzer-no-link,address,undefined over the whole tree) it links
# libFuzzer, otherwise mutation_driver.cc (corpus replay + random mutations).
# Either way `ctest -L fuzz` runs each for KERF_FUZZ_SECONDS and stops by
# itself; the corpus (seeds and every regression input) is replayed first.
set(KERF_FUZZ_SECONDS 10 CACHE STRING "seconds each fuzz target runs under ctest")

add_custom_target(kerf_fuzz_targets)
function(kerf_fuzz_target name)
  # CORPUS: the seed folder (default corpus/NAME in the source tree).
  cmake_parse_arguments(ARG "" "CORPUS" "LIBS" ${ARGN})
  if(NOT ARG_CORPUS)
    set(ARG_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  set(target fuzz_${name})
  if(KERF_FUZZ)
    add_executable(${target} ${name}_fuzz.cc)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${target} ${name}_fuzz.cc mutation_driver.cc)
  endif()
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} kerf_warnings)
  add_dependencies(kerf_fuzz_targets ${target})
  # libFuzzer adds what it finds to its first folder: a scratch one, never the
  # source tree's corpus.
  set(scratch ${CMAKE_CURRENT_BINARY_DIR}/found/${name})
  file(MAKE_DIRECTORY ${scratch})
  set(seconds ${KERF_FUZZ_SECONDS})
  if(KERF_SANITIZE)
    set(seconds 5)  # the sanitized suite replays the corpus, a short run after it
  endif()
  add_test(NAME ${target}
    COMMAND ${target} -max_total_time=${seconds} -timeout=10 -rss_limit_mb=3072
            -max_len=65536 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/
            ${scratch} ${ARG_CORPUS})
  set_tests_properties(${target} PROPERTIES LABELS fuzz TIMEOUT 180
    ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
endfunction()

kerf_fuzz_target(image LIBS kerf_core opencv_imgcodecs)
kerf_fuzz_target(calibration LIBS kerf_core)
kerf_fuzz_target(kmap LIBS kerf_mapformat)
kerf_fuzz_target(kbeam LIBS kerf_mapstore)
kerf_fuzz_target(tslam LIBS kerf_tslam_io)
kerf_fuzz_target(ply LIBS kerf_core)
kerf_fuzz_target(scene LIBS kerf_synth)
kerf_fuzz_target(kerfd_config LIBS kerf_service)
kerf_fuzz_target(tum LIBS kerf_core)
kerf_fuzz_target(board_spec LIBS kerf_core)
# Seeded with the real codebooks, read from ../shared (never copied in).
kerf_fuzz_target(stag_codebook LIBS kerf_markers CORPUS ${KERF_SHARED_DATA_DIR}/stag)

# Writes the seed corpus (valid files of every format, from the writers) and
# the crafted regression inputs into corpus/: run once after a format change,
# commit what it writes (docs/fuzzing.md).
add_executable(fuzz_make_corpus make_corpus.cc)
target_include_directories(fuzz_make_corpus PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_make_corpus PRIVATE kerf_mapstore kerf_mapformat kerf_map_proto
                      kerf_synth kerf_core opencv_imgcodecs kerf_warnings)
