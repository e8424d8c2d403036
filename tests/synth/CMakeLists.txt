# The renderer's building blocks (marker textures, STag codebooks, TUM files)
# and the renderer itself, checked against detectors and ground truth.
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
kerf_test(stag_codebook_test SOURCES stag_codebook_test.cc LIBS kerf_markers LABEL unit)
kerf_test(marker_texture_test SOURCES marker_texture_test.cc
  LIBS kerf_markers opencv_aruco PkgConfig::APRILTAG LABEL unit)
kerf_test(tum_trajectory_test SOURCES tum_trajectory_test.cc LIBS kerf_core LABEL unit)
kerf_test(planar_render_test SOURCES planar_render_test.cc
  LIBS kerf_synth opencv_calib3d PkgConfig::APRILTAG LABEL unit)
kerf_test(beam_solid_test SOURCES beam_solid_test.cc LIBS kerf_synth LABEL unit)
kerf_test(scene_renderer_test SOURCES scene_renderer_test.cc
  LIBS kerf_synth opencv_aruco PkgConfig::APRILTAG LABEL unit)
kerf_test(sequence_test SOURCES sequence_test.cc LIBS kerf_synth nlohmann_json::nlohmann_json LABEL unit)
kerf_test(synthetic_image_source_test SOURCES synthetic_image_source_test.cc LIBS kerf_synth LABEL unit)
kerf_test(joint_face_tags_test SOURCES joint_face_tags_test.cc LIBS kerf_synth LABEL unit)
# Absurd scene values refused with the field named, also by the `kerf synth` binary.
kerf_test(scene_check_test SOURCES scene_check_test.cc LIBS kerf_synth LABEL unit TIMEOUT 120)
add_dependencies(scene_check_test kerf)
