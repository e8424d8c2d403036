# Layer 0: geometry, camera models, calibration I/O, meshes, image sources.
pkg_check_modules(V4L2 REQUIRED IMPORTED_TARGET libv4l2)
# opencv_aruco (ChArUco boards for calibration) stays private.
kerf_module(kerf_core
  PUBLIC_LIBS Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d
  PRIVATE_LIBS PkgConfig::V4L2 opencv_aruco)
# Installed with the SDK (find_package(Kerf) -> Kerf::kerf_core): clients that
# draw, such as kerf-monitor, use its camera models, geometry and contour
# projection.
add_library(Kerf::kerf_core ALIAS kerf_core)
set_property(GLOBAL APPEND PROPERTY KERF_EXPORT_TARGETS kerf_core)
file(GLOB kerf_core_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
install(FILES ${kerf_core_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/server/core)
