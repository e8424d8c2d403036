# Fabrication tracking (server/tracking): multi-marker PnP, pose covariance,
# the tracker, the overlay and the paper's evaluation metrics. Simulated tool sequences
# (tool_sequence.cc) give exact ground truth without images.
add_library(kerf_tracking_test_support STATIC tool_sequence.cc)
target_link_libraries(kerf_tracking_test_support PUBLIC kerf_slam kerf_tracking PRIVATE kerf_warnings)
target_include_directories(kerf_tracking_test_support PUBLIC ${PROJECT_SOURCE_DIR})

kerf_test(tracking_multi_marker_pnp_test SOURCES multi_marker_pnp_test.cc
          LIBS kerf_tracking_test_support kerf_tracking LABEL unit TIMEOUT 120)
kerf_test(tracking_tracker_test SOURCES tracker_test.cc
          LIBS kerf_tracking_test_support kerf_tracking LABEL unit TIMEOUT 120)
kerf_test(tracking_pose_evaluation_test SOURCES pose_evaluation_test.cc
          LIBS kerf_tracking LABEL unit TIMEOUT 60)
kerf_test(tracking_overlay_test SOURCES overlay_test.cc
          LIBS kerf_tracking_test_support kerf_tracking LABEL unit TIMEOUT 60)
# Rendered fabrication clips (tools/synth) through the real STag detector.
kerf_test(tracking_rendered_test SOURCES rendered_tracking_test.cc
          LIBS kerf_tracking kerf_synth kerf_markers LABEL integration TIMEOUT 300)
kerf_test(tracking_cli_test SOURCES cli_test.cc LIBS kerf_cli LABEL unit TIMEOUT 60)
kerf_test(tracking_pose_covariance_test SOURCES pose_covariance_test.cc
          LIBS kerf_tracking_test_support kerf_tracking LABEL unit TIMEOUT 60)
# A fisheye clip tracked through `kerf track` with TSLAM's `fisheye_model: 1`
# calibration file (issue #20 item 5).
kerf_test(tracking_calibration_convention_test SOURCES calibration_convention_tracking_test.cc
          LIBS kerf_cli kerf_synth LABEL integration TIMEOUT 300)
