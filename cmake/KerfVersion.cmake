# One place for the version numbers users see (docs/versioning.md):
#   PROJECT_VERSION        the release (kerf --version, the .deb, kerf/status)
#   KERF_PROTOCOL_VERSION  the DDS protocol of idl/kerf.idl (bumped when a type
#                          or topic changes; N talks to N-1 and N+1)
#   KERF_MAP_FORMAT_*      the .kmap format, read from mapstore/map_file.h
#   KERF_CLIENT_SOVERSION  libkerf_client's SONAME: major.minor while the
#                          major is 0 (a 0.x minor may change the ABI), the
#                          major from 1.0 on
set(KERF_PROTOCOL_VERSION 3)
# Lower-case, as Debian names it (/usr/share/doc/kerf).
set(KERF_DOC_DIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/kerf)
file(STRINGS ${PROJECT_SOURCE_DIR}/mapstore/map_file.h kerf_map_major REGEX "kMapFormatMajor = [0-9]+")
file(STRINGS ${PROJECT_SOURCE_DIR}/mapstore/map_file.h kerf_map_minor REGEX "kMapFormatMinor = [0-9]+")
string(REGEX REPLACE ".*= ([0-9]+).*" "\\1" KERF_MAP_FORMAT_MAJOR "${kerf_map_major}")
string(REGEX REPLACE ".*= ([0-9]+).*" "\\1" KERF_MAP_FORMAT_MINOR "${kerf_map_minor}")
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(KERF_CLIENT_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(KERF_CLIENT_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/kerf_version.h.in
               ${PROJECT_BINARY_DIR}/generated/kerf_version.h @ONLY)
add_library(kerf_version INTERFACE)
target_include_directories(kerf_version INTERFACE $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>)
