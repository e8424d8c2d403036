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
# Protocol N-1 <-> N: peers built from earlier versions' IDL (compat/):
# release 0.1.0 (protocol 2) and the pre-release protocol 1.
find_package(CycloneDDS 0.10 REQUIRED)
foreach(version release_0_1 protocol1)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/idl_${version})
  add_custom_command(OUTPUT ${out}/kerf_${version}.c ${out}/kerf_${version}.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out}
    COMMAND idlc -Wno-implicit-extensibility -o ${out}
            ${CMAKE_CURRENT_SOURCE_DIR}/compat/kerf_${version}.idl
    DEPENDS compat/kerf_${version}.idl VERBATIM)
  add_executable(peer_${version} compat/old_protocol_peer.cc ${out}/kerf_${version}.c
                 ${PROJECT_SOURCE_DIR}/idl/wire.cc)
  target_include_directories(peer_${version} PRIVATE ${out} ${PROJECT_SOURCE_DIR})
  target_compile_definitions(peer_${version} PRIVATE KERF_PEER_TYPES_H="kerf_${version}.h")
  target_link_libraries(peer_${version} PRIVATE CycloneDDS::ddsc)
endforeach()
kerf_test(client_protocol_compat_test SOURCES compat/protocol_compat_test.cc
  LIBS kerf_client kerf_child_process LABEL integration TIMEOUT 120)
add_dependencies(client_protocol_compat_test peer_release_0_1 peer_protocol1 kerfd)
