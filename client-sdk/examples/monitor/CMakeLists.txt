# kerf-monitor: a client that draws the beam's contours and the tool cameras
# in a 3D view (PNG frames / a video; a window with --show when highgui and
# DISPLAY are there). Needs only the SDK and core (the contour projection,
# server/core/mesh_contours.h), so it builds in the tree and against an
# installed Kerf like any outside client:
#   cmake -S client-sdk/examples/monitor -B build-monitor -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.25)
if(NOT TARGET Kerf::kerf_client)
  project(kerf_monitor LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  find_package(Kerf REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
endif()
add_executable(kerf_monitor monitor.cc monitor_view.cc)
set_target_properties(kerf_monitor PROPERTIES OUTPUT_NAME kerf-monitor)
target_link_libraries(kerf_monitor PRIVATE Kerf::kerf_client Kerf::kerf_core CLI11::CLI11
  nlohmann_json::nlohmann_json)
if(TARGET kerf_warnings)
  target_link_libraries(kerf_monitor PRIVATE kerf_warnings)
endif()
find_package(OpenCV QUIET COMPONENTS highgui)
if(TARGET opencv_highgui)
  target_link_libraries(kerf_monitor PRIVATE opencv_highgui)
  target_compile_definitions(kerf_monitor PRIVATE KERF_MONITOR_HIGHGUI)
endif()
install(TARGETS kerf_monitor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
