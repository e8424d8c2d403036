# find_package(Kerf) for installed builds: the client SDK (kerf_client, kerf_idl)
# and core (kerf_core, for clients that draw).
include(CMakePackageConfigHelpers)
set(KERF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Kerf)
get_property(kerf_export_targets GLOBAL PROPERTY KERF_EXPORT_TARGETS)
if(kerf_export_targets)
  install(TARGETS ${kerf_export_targets} kerf_warnings EXPORT KerfTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT KerfTargets NAMESPACE Kerf:: DESTINATION ${KERF_CMAKE_DIR})
endif()
configure_package_config_file(cmake/KerfConfig.cmake.in
  ${PROJECT_BINARY_DIR}/KerfConfig.cmake INSTALL_DESTINATION ${KERF_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/KerfConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/KerfConfig.cmake ${PROJECT_BINARY_DIR}/KerfConfigVersion.cmake
        DESTINATION ${KERF_CMAKE_DIR})
