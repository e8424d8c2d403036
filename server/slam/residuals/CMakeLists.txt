# The map-level residual check (CheckMapResiduals) without Ceres, for the
# light CLI; kerf_slam links it.
kerf_module(kerf_map_residuals PUBLIC_LIBS kerf_core kerf_mapformat)
