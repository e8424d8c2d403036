# Tracking benchmarks on rendered fabrication frames (figures: docs/benchmarks/tracking.md).
add_library(kerf_bench_tracking_clip STATIC rendered_clip.cc)
target_link_libraries(kerf_bench_tracking_clip PUBLIC kerf_synth kerf_markers
                      PRIVATE kerf_warnings)
target_include_directories(kerf_bench_tracking_clip PUBLIC ${PROJECT_SOURCE_DIR})

# Latency per frame (one tracker, one core).
add_executable(bench_tracking bench_tracking.cc)
target_link_libraries(bench_tracking PRIVATE kerf_bench_tracking_clip kerf_tracking kerf_synth
                      kerf_markers benchmark::benchmark kerf_warnings)

# How many 30 fps tool cameras the machine sustains (N tracker threads, one map).
add_executable(bench_multi_camera bench_multi_camera.cc)
target_link_libraries(bench_multi_camera PRIVATE kerf_bench_tracking_clip kerf_tracking
                      benchmark::benchmark Threads::Threads kerf_warnings)

# Accuracy and coverage per fabrication condition (lens, layout, tool head,
# chips, cut tags, moved beam, tools): a Markdown table.
add_executable(bench_tracking_scenarios bench_tracking_scenarios.cc)
target_link_libraries(bench_tracking_scenarios PRIVATE kerf_tracking kerf_synth kerf_markers
                      kerf_warnings)
target_include_directories(bench_tracking_scenarios PRIVATE ${PROJECT_SOURCE_DIR})
