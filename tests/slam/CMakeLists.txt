# Mapping: bundle adjustment, marker ambiguity, the map builder, merge and
# quality on simulated observations (server/slam/synthetic_scene.h).
kerf_test(slam_marker_pose_ambiguity_test SOURCES marker_pose_ambiguity_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 60)
kerf_test(slam_bundle_adjustment_test SOURCES bundle_adjustment_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 120)
kerf_test(slam_map_builder_test SOURCES map_builder_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 120)
kerf_test(slam_map_quality_test SOURCES map_quality_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 60)
kerf_test(slam_map_merge_test SOURCES map_merge_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 120)
kerf_test(slam_map_keypoint_bundle_test SOURCES map_keypoint_bundle_test.cc
          LIBS kerf_slam kerf_mapformat LABEL unit TIMEOUT 60)
kerf_test(slam_map_interop_test SOURCES map_interop_test.cc
          LIBS kerf_slam kerf_mapformat LABEL unit TIMEOUT 60)
kerf_test(slam_segmented_map_builder_test SOURCES segmented_map_builder_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 120)
kerf_test(slam_map_evaluation_test SOURCES map_evaluation_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 60)
kerf_test(slam_cmd_map_test SOURCES cmd_map_test.cc
          LIBS kerf_cli LABEL integration TIMEOUT 120)
kerf_test(slam_map_from_images_test SOURCES map_from_images_test.cc
          LIBS kerf_cli LABEL integration TIMEOUT 180)
kerf_test(slam_mapping_detection_test SOURCES mapping_detection_test.cc
          LIBS kerf_slam kerf_synth kerf_markers LABEL integration TIMEOUT 120)
kerf_test(slam_rendered_mapping_test SOURCES rendered_mapping_test.cc
          LIBS kerf_slam kerf_synth kerf_markers LABEL integration TIMEOUT 240)
# Hybrid keypoints on rendered beams (tags only at the ends of a 3 m beam;
# background keypoints against a tag-rich map).
kerf_test(slam_keypoint_mapping_test SOURCES keypoint_mapping_test.cc
          LIBS kerf_slam kerf_synth kerf_markers LABEL integration TIMEOUT 300)
# Warped-map check on rendered rolling-shutter vs global-shutter sweeps.
kerf_test(slam_warped_map_rolling_shutter_test SOURCES warped_map_rolling_shutter_test.cc
          LIBS kerf_slam kerf_synth kerf_markers LABEL integration TIMEOUT 240)
kerf_test(slam_warped_map_residual_test SOURCES warped_map_residual_test.cc
          LIBS kerf_slam LABEL unit TIMEOUT 60)
