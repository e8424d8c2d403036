# The one child-process helper of the test suites and the benchmarks
# (kerfd, ddsperf, kerf synth as subprocesses). Header-only: see
# child_process.h for why.
add_library(kerf_child_process INTERFACE)
target_include_directories(kerf_child_process INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(kerf_child_process INTERFACE Threads::Threads)
