# kerf-monitor: a client that draws the beam's contours and the tool cameras
# in a 3D view (PNG frames / a video; a window with --show when highgui and
# DISPLAY are there). Needs only the SDK and core (the contour projection,
# server/core/mesh_contours.h).
add_executable(kerf_monitor monitor.cc monitor_view.cc)
set_target_properties(kerf_monitor PROPERTIES OUTPUT_NAME kerf-monitor)
target_link_libraries(kerf_monitor PRIVATE kerf_client kerf_core CLI11::CLI11
  nlohmann_json::nlohmann_json kerf_warnings)
find_package(OpenCV QUIET COMPONENTS highgui)
if(TARGET opencv_highgui)
  target_link_libraries(kerf_monitor PRIVATE opencv_highgui)
  target_compile_definitions(kerf_monitor PRIVATE KERF_MONITOR_HIGHGUI)
endif()
install(TARGETS kerf_monitor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
