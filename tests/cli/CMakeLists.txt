# `kerf` commands that belong to no single area (tools/kerf/cmd_bench.cc).
kerf_test(bench_cli_test SOURCES bench_cli_test.cc LIBS kerf_cli LABEL integration TIMEOUT 120)
# `kerf map` refuses a rolling-shutter (warped) map unless --allow-warped.
kerf_test(map_warped_cli_test SOURCES map_warped_cli_test.cc LIBS kerf_cli kerf_synth
          LABEL integration TIMEOUT 240)
# kerf detect/track/map/calibrate on a folder with a crafted PNG and a zero-byte
# frame: named and skipped, never an abort (issue #13).
kerf_test(bad_image_cli_test SOURCES bad_image_cli_test.cc LIBS kerf_cli kerf_synth
          LABEL integration TIMEOUT 300)
add_dependencies(bad_image_cli_test kerf)
# Numeric options refuse nan/inf/negative counts before any work (issue #13).
kerf_test(cli_numbers_test SOURCES cli_numbers_test.cc LABEL integration TIMEOUT 120)
add_dependencies(cli_numbers_test kerf)
