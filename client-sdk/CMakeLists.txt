# The client SDK: kerf::Client (client.h) and its C ABI (kerf_client.h), one
# SHARED library with only Cyclone DDS as a runtime dependency. Installed with
# the CMake package config (find_package(Kerf) -> Kerf::kerf_client).
find_package(CycloneDDS 0.10 REQUIRED)
add_library(kerf_client SHARED client.cc predict.cc one_euro_filter.cc kerf_client_c.cc
            kerf_client_c_more.cc)
target_include_directories(kerf_client PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The IDL types and Eigen stay private: the public headers are plain C++/C.
target_link_libraries(kerf_client PRIVATE kerf_idl kerf_version Eigen3::Eigen Threads::Threads kerf_warnings)
set_target_properties(kerf_client PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${KERF_CLIENT_SOVERSION}
  CXX_VISIBILITY_PRESET default)
set_property(GLOBAL APPEND PROPERTY KERF_EXPORT_TARGETS kerf_client)
install(FILES client.h kerf_client.h one_euro_filter.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/client-sdk)

# Examples built in the tree: the monitor (installed as kerf-monitor).
add_subdirectory(examples/monitor)
# The Python package `kerf` (client + offline helpers) and the C# binding.
add_subdirectory(python)
add_subdirectory(csharp)
