# Bridging a 3 m beam with tags only at the ends (docs/benchmarks/mapping.md):
# a plain program printing a markdown table, keypoints off and on.
add_executable(bench_bridging bench_bridging.cc)
target_link_libraries(bench_bridging PRIVATE kerf_slam kerf_synth kerf_markers kerf_mapformat
                      kerf_warnings)
