# Recording and replay (kerf_record): the bag writer/reader and CDR (unit),
# an independent Python reader (interop), faults (SIGKILL mid-write, a full
# tmpfs), and kerfd + kerf record / replay as processes (integration).
kerf_test(record_test SOURCES bag_test.cc
  LIBS kerf_record nlohmann_json::nlohmann_json LABEL unit TIMEOUT 120)
target_compile_definitions(record_test PRIVATE
  KERF_READ_BAG_PY="${CMAKE_CURRENT_SOURCE_DIR}/read_bag.py")
kerf_test(record_process_test SOURCES record_process_test.cc ../service/loopback_env.cc
  LIBS kerf_record nlohmann_json::nlohmann_json LABEL integration TIMEOUT 180)
target_compile_definitions(record_process_test PRIVATE
  KERF_READ_BAG_PY="${CMAKE_CURRENT_SOURCE_DIR}/read_bag.py")
add_dependencies(record_process_test kerf kerf_engine kerfd)
kerf_test(record_kerfd_test SOURCES record_kerfd_test.cc ../service/loopback_env.cc
  LIBS kerf_record kerf_core nlohmann_json::nlohmann_json opencv_imgcodecs LABEL integration TIMEOUT 600)
add_dependencies(record_kerfd_test kerf kerf_engine kerfd kerf-web-fixture)
