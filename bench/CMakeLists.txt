# Google Benchmark programs, one per area; bench/run-benchmarks.sh runs them
# and docs/benchmarks.md records the figures with the machine they ran on.
foreach(area core markers synth slam tracking reconstruct mapstore service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
add_subdirectory(bridging)
