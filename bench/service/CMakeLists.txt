# Service benchmarks: against kerfd processes over loopback DDS, with
# ddsperf ping/pong in the same run for reference.
add_executable(bench_service bench_service.cc)
target_link_libraries(bench_service PRIVATE kerf_client kerf_core kerf_child_process benchmark::benchmark
  Threads::Threads kerf_warnings)
target_compile_definitions(bench_service PRIVATE
  KERF_BENCH_KERFD="$<TARGET_FILE:kerfd>" KERF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_service kerfd)

# The real image pipeline end to end: kerfd with 1, 2, 4 image tools replaying
# rendered fabrication clips (rendered once with `kerf synth`, cached here).
add_executable(bench_image_pipeline bench_image_pipeline.cc)
target_link_libraries(bench_image_pipeline PRIVATE kerf_client kerf_mapstore kerf_slam
  kerf_child_process benchmark::benchmark Threads::Threads kerf_warnings)
target_compile_definitions(bench_image_pipeline PRIVATE
  KERF_BENCH_KERFD="$<TARGET_FILE:kerfd>" KERF_BENCH_KERF="$<TARGET_FILE:kerf>"
  KERF_BENCH_IMAGE_DATA="${CMAKE_CURRENT_BINARY_DIR}/image-data"
  KERF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_image_pipeline kerfd kerf)
