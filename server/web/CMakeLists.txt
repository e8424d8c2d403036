# Layer 3: the workshop screen (HTTP + WebSocket in kerfd). The transport
# (websocketpp + asio, wspp/) stays private behind http_transport.h:
# kerf_service and kerfd's other parts never see it.
add_subdirectory(wspp)
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
kerf_module(kerf_web
  PUBLIC_LIBS kerf_service kerf_core
  PRIVATE_LIBS kerf_web_wspp nlohmann_json::nlohmann_json kerf_mapstore
               opencv_core opencv_imgproc opencv_imgcodecs)
# The page's files: installed to share/kerf/web; the build falls back to the
# source tree so a build-tree kerfd serves the current files (docs/web.md).
include(GNUInstallDirs)
target_compile_definitions(kerf_web PRIVATE
  KERF_WEB_INSTALLED_ASSETS="${CMAKE_INSTALL_FULL_DATADIR}/kerf/web"
  KERF_WEB_SOURCE_ASSETS="${CMAKE_CURRENT_SOURCE_DIR}/assets")
install(DIRECTORY assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kerf/web)
