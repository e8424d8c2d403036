# Layer 2: tracking a tool camera against a stored map (multi-marker PnP, pose
# covariance, the tracker, the AR overlay, the paper's pose evaluation). Only
# Ceres' header-only Jet is used (forward-mode autodiff), hence private.
find_package(Ceres 2.1 REQUIRED)
kerf_module(kerf_tracking
  PUBLIC_LIBS kerf_core kerf_markers kerf_mapformat
  PRIVATE_LIBS Ceres::ceres)
