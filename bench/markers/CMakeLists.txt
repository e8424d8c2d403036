# Marker detectors on rendered 1280x720 frames (needs the tests' renderer).
if(TARGET kerf_marker_render)
  add_executable(bench_markers bench_markers.cc)
  target_link_libraries(bench_markers PRIVATE kerf_marker_render kerf_markers benchmark::benchmark
                        kerf_warnings)
endif()
# The evaluation on rendered sequences of the synthetic workshop (tools/synth).
if(TARGET kerf_synth)
  add_executable(bench_marker_eval bench_marker_eval.cc)
  target_link_libraries(bench_marker_eval PRIVATE kerf_synth kerf_markers kerf_warnings)
endif()
