kerf_test(map_file_test SOURCES map_file_test.cc LIBS kerf_mapformat LABEL unit)
kerf_test(map_store_test SOURCES map_store_test.cc
  LIBS kerf_mapstore kerf_tslam_io nlohmann_json::nlohmann_json LABEL unit)
kerf_test(store_crash_test SOURCES store_crash_test.cc LIBS kerf_mapstore LABEL integration
  TIMEOUT 120)
kerf_test(store_concurrency_test SOURCES store_concurrency_test.cc LIBS kerf_mapstore
  LABEL integration TIMEOUT 120)
kerf_test(maps_cli_test SOURCES maps_cli_test.cc
  LIBS kerf_cli kerf_mapstore nlohmann_json::nlohmann_json LABEL integration TIMEOUT 120)
kerf_test(store_paths_test SOURCES store_paths_test.cc LIBS kerf_mapstore LABEL unit)
kerf_test(map_validation_test SOURCES map_validation_test.cc LIBS kerf_mapstore kerf_mapformat kerf_tslam_io LABEL unit)
kerf_test(current_policy_test SOURCES current_policy_test.cc
  LIBS kerf_mapstore nlohmann_json::nlohmann_json LABEL unit)
