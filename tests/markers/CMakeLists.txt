# Marker detectors against rendered ground truth.
add_library(kerf_marker_render STATIC marker_render.cc)
target_link_libraries(kerf_marker_render PUBLIC kerf_markers kerf_core PRIVATE kerf_warnings)
target_include_directories(kerf_marker_render PUBLIC ${PROJECT_SOURCE_DIR})

kerf_test(stag_code_matcher_test SOURCES stag_code_matcher_test.cc LIBS kerf_markers LABEL unit)
kerf_test(stag_detector_test SOURCES stag_detector_test.cc LIBS kerf_marker_render LABEL unit)
kerf_test(stag_alias_test SOURCES stag_alias_test.cc LIBS kerf_marker_render LABEL unit)
kerf_test(apriltag_aruco_test SOURCES apriltag_aruco_test.cc LIBS kerf_marker_render LABEL unit)
kerf_test(marker_pose_test SOURCES marker_pose_test.cc LIBS kerf_marker_render LABEL unit)
kerf_test(stripes_test SOURCES stripes_test.cc LIBS kerf_stripes kerf_markers LABEL unit)
kerf_test(detect_images_test SOURCES detect_images_test.cc LIBS kerf_marker_render nlohmann_json::nlohmann_json LABEL unit)
kerf_test(corner_scale_bias_test SOURCES corner_scale_bias_test.cc LIBS kerf_marker_render LABEL unit)
kerf_test(occluded_tag_test SOURCES occluded_tag_test.cc LIBS kerf_marker_render LABEL unit)
