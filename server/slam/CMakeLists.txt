# Layer 2: mapping, relocalization, bundle adjustment (Ceres).
find_package(Ceres 2.1 REQUIRED)
add_subdirectory(residuals)
kerf_module(kerf_slam
  PUBLIC_LIBS kerf_core kerf_markers kerf_mapformat kerf_tslam_io kerf_map_residuals
  PRIVATE_LIBS Ceres::ceres opencv_features2d)
