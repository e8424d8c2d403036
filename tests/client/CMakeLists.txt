# The client SDK: prediction (unit) and the C ABI against a real server on
# loopback DDS (integration).
kerf_test(client_predict_test SOURCES predict_test.cc
  LIBS kerf_client Eigen3::Eigen LABEL unit TIMEOUT 30)
# predict.h is internal to the SDK's build: the test compiles its .cc too.
target_sources(client_predict_test PRIVATE ${PROJECT_SOURCE_DIR}/client-sdk/predict.cc)
kerf_test(client_one_euro_filter_test SOURCES one_euro_filter_test.cc
  LIBS kerf_client Eigen3::Eigen LABEL unit TIMEOUT 30)
kerf_test(client_c_abi_test SOURCES ../service/loopback_env.cc c_abi_test.cc
  LIBS kerf_client kerf_service LABEL integration TIMEOUT 60)
# find_package(Kerf) from an installed build: a separate consumer project.
add_test(NAME client_find_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/find_package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(client_find_package PROPERTIES LABELS integration TIMEOUT 300)
# The monitor example (client-sdk/examples/monitor) against a kerfd process:
# the written picture has the beam's contours where the projection says.
kerf_test(client_monitor_test SOURCES monitor_test.cc
  LIBS kerf_core nlohmann_json::nlohmann_json opencv_imgcodecs LABEL integration TIMEOUT 90)
add_dependencies(client_monitor_test kerfd kerf_monitor)
