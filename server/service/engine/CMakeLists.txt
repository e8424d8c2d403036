# The engine behind kerfd's seams: image sources, the marker tracker, the map
# store. Separate from kerf_service so the DDS service and its tests build
# without the engine layers.
kerf_module(kerf_service_engine
  PUBLIC_LIBS kerf_service kerf_core
  PRIVATE_LIBS kerf_markers kerf_slam kerf_tracking kerf_mapstore kerf_idl)
