# `kerf` commands that belong to no single area (tools/kerf/cmd_bench.cc).
kerf_test(bench_cli_test SOURCES bench_cli_test.cc LIBS kerf_cli LABEL integration TIMEOUT 120)
# `kerf map` refuses a rolling-shutter (warped) map unless --allow-warped.
kerf_test(map_warped_cli_test SOURCES map_warped_cli_test.cc LIBS kerf_cli kerf_synth
          LABEL integration TIMEOUT 240)
