find_package(Ceres REQUIRED)

kerf_test(geometry_test SOURCES geometry_test.cc LIBS kerf_core LABEL unit)
kerf_test(sample_stats_test SOURCES sample_stats_test.cc LIBS kerf_core LABEL unit)
kerf_test(atomic_file_test SOURCES atomic_file_test.cc LIBS kerf_core LABEL unit)
kerf_test(camera_test SOURCES camera_test.cc LIBS kerf_core Ceres::ceres LABEL unit)
kerf_test(calibration_io_test SOURCES calibration_io_test.cc LIBS kerf_core LABEL unit)
kerf_test(calibration_conventions_test SOURCES calibration_conventions_test.cc LIBS kerf_core
          LABEL unit)
kerf_test(image_source_test SOURCES image_source_test.cc LIBS kerf_core LABEL unit)
kerf_test(v4l2_support_test SOURCES v4l2_support_test.cc LIBS kerf_core LABEL unit)
kerf_test(calibrate_test SOURCES calibrate_test.cc board_render.cc view_pose.cc LIBS kerf_core opencv_aruco LABEL unit TIMEOUT 120)
# `kerf calibrate` itself (links the whole CLI).
kerf_test(calibrate_cli_test SOURCES calibrate_cli_test.cc board_render.cc LIBS kerf_cli kerf_core
          LABEL integration TIMEOUT 120)
# The same check with the synthetic workshop's planar renderer (tools/synth).
kerf_test(calibrate_synth_test SOURCES calibrate_synth_test.cc board_render.cc view_pose.cc
          LIBS kerf_core kerf_synth LABEL unit TIMEOUT 120)
