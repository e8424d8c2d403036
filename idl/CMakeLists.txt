# DDS types generated with Cyclone DDS's idlc at build time (C language
# binding): Kerf's own types (kerf.idl) and the ROS 2 message subset used for
# interoperability (ros2/*.idl, with ROS 2's dds_ type names).
find_package(CycloneDDS 0.10 REQUIRED)

set(kerf_idl_files
  ${CMAKE_CURRENT_SOURCE_DIR}/kerf.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/ros2/builtin_interfaces.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/ros2/std_msgs.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/ros2/geometry_msgs.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/ros2/tf2_msgs.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/ros2/sensor_msgs.idl)

# Generated files mirror the IDL tree under <build>/idl/gen (idlc writes
# `#include "ros2/std_msgs.h"` for `#include "ros2/std_msgs.idl"`), so they are
# included as "kerf.h" and "ros2/tf2_msgs.h". Only kerf_service and kerf_client
# sources include them; no public Kerf header does.
set(kerf_idl_out ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(kerf_idl_sources)
set(kerf_idl_headers)
foreach(idl ${kerf_idl_files})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${idl})
  get_filename_component(rel_dir ${rel} DIRECTORY)
  get_filename_component(name ${idl} NAME_WE)
  set(out_dir ${kerf_idl_out}/${rel_dir})
  set(c_file ${out_dir}/${name}.c)
  set(h_file ${out_dir}/${name}.h)
  add_custom_command(
    OUTPUT ${c_file} ${h_file}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
    COMMAND idlc -Wno-implicit-extensibility -I ${CMAKE_CURRENT_SOURCE_DIR} -o ${out_dir} ${idl}
    DEPENDS ${kerf_idl_files}
    COMMENT "idlc ${rel}"
    VERBATIM)
  list(APPEND kerf_idl_sources ${c_file})
  list(APPEND kerf_idl_headers ${h_file})
endforeach()

# The generated C plus wire.cc (topic names, QoS, time conversions shared by
# server and client). The generated files are compiled without Kerf's -Werror
# set (they are not ours); wire.cc gets it.
add_library(kerf_idl STATIC ${kerf_idl_sources} wire.cc)
target_include_directories(kerf_idl PUBLIC
  $<BUILD_INTERFACE:${kerf_idl_out}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/kerf/idl>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kerf_idl PUBLIC CycloneDDS::ddsc)
set(kerf_idl_wire_flags -Wall -Wextra -Wpedantic)
if(KERF_WERROR)
  list(APPEND kerf_idl_wire_flags -Werror)
endif()
set_source_files_properties(wire.cc PROPERTIES COMPILE_OPTIONS "${kerf_idl_wire_flags}")
set_target_properties(kerf_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
set_property(GLOBAL APPEND PROPERTY KERF_EXPORT_TARGETS kerf_idl)
install(DIRECTORY ${kerf_idl_out}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/kerf/idl FILES_MATCHING PATTERN "*.h")
install(FILES wire.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/idl)
install(FILES ${kerf_idl_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/kerf/idl)
