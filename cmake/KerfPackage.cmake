# Installation into FHS places and the Debian package (docs/install.md):
#   /usr/bin/kerf, /usr/bin/kerfd, /usr/bin/kerf-monitor
#   /usr/libexec/kerf/kerf-engine          (kerf's heavy commands)
#   /usr/lib/<multiarch>/libkerf_client.so.<soversion>, headers, CMake package
#   /usr/lib/python3/dist-packages/kerf    (the Python package)
#   /usr/lib/systemd/system/kerfd.service
#   /etc/kerf/kerfd.yaml, /etc/kerf/cyclonedds-loopback.xml (conffiles)
#   /usr/share/man/man1/{kerf,kerfd,kerf-monitor}.1 (help2man)
#   /usr/share/kerf/web                    (the workshop screen's page files)
#   /usr/share/doc/kerf/...
# The store (/var/lib/kerf, systemd's StateDirectory) is never a packaged
# file: removing or purging the package leaves it alone.
set(KERF_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING "systemd unit folder (relative to the prefix)")

install(FILES deploy/systemd/kerfd.service DESTINATION ${KERF_SYSTEMD_UNIT_DIR})
# The configuration goes to /etc/kerf for the /usr prefix (the package) and
# to PREFIX/etc/kerf otherwise, decided when installing: `cmake --install
# --prefix /tmp/x` must not write the machine's /etc.
install(CODE "
  if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(kerf_etc /etc/kerf)
  else()
    set(kerf_etc \"\${CMAKE_INSTALL_PREFIX}/etc/kerf\")
  endif()
  file(INSTALL DESTINATION \"\${kerf_etc}\" TYPE FILE FILES  # DESTDIR applies
       \"${PROJECT_SOURCE_DIR}/deploy/debian/kerfd.yaml\"
       \"${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml\")
  message(STATUS \"kerf: prefix \${CMAKE_INSTALL_PREFIX} DESTDIR '\$ENV{DESTDIR}' -> \${kerf_etc}\")
")
install(FILES README.md docs/install.md docs/versioning.md docs/protocol.md docs/formats.md
              docs/core.md docs/tracking.md
        DESTINATION ${KERF_DOC_DIR})

# Man pages from --help (help2man), one per installed command.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  set(kerf_man_pages)
  foreach(entry "kerf|kerf|pose server command line: map, track, store, evaluate"
                "kerfd|kerfd|Kerf pose server (tool poses and beam meshes over DDS)"
                "kerf_monitor|kerf-monitor|beam contours and tool cameras from kerfd")
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 target)
    list(GET parts 1 name)
    list(GET parts 2 description)
    set(page ${PROJECT_BINARY_DIR}/man/${name}.1)
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --version-string=${PROJECT_VERSION}
              --name=${description} --output=${page} $<TARGET_FILE:${target}>
      DEPENDS ${target} VERBATIM)
    list(APPEND kerf_man_pages ${page})
  endforeach()
  add_custom_target(kerf_man ALL DEPENDS ${kerf_man_pages})
  install(FILES ${kerf_man_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
endif()

# make package -> kerf_<version>_amd64.deb
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME kerf)
set(CPACK_PACKAGE_VENDOR "Kerf")
set(CPACK_PACKAGE_CONTACT "Kerf developers <kerf@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "kerfd tracks cameras on woodworking tools against tagged timber beams and publishes\n"
    "their poses and the beams' meshes over DDS; kerf maps beams, manages the store and\n"
    "evaluates; the client SDK (C++, C, Python, C#) subscribes.")
string(REPLACE ";" "" CPACK_PACKAGE_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
set(CPACK_PACKAGE_INSTALL_DIRECTORY /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # kerf_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://localhost/kerf")
# Library dependencies from the binaries' NEEDED entries (dpkg-shlibdeps),
# plus the Python the binding modules were built for (this minor version
# only: their ABI tag), what the Python package imports and the web view's three.js (kerfd
# serves it from /usr/share/javascript/three, docs/web.md).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${PROJECT_BINARY_DIR}/client-sdk)
# No shlibs file: nothing outside this package links libkerf_client through
# a Debian dependency. CPack adds its standard ldconfig postinst/postrm for
# the library; those are the package's only maintainer scripts.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "${KERF_PYTHON_DEB_DEPENDS}, libjs-three")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "python3-matplotlib, mono-runtime")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/deploy/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Only what users run and link against (not the test tree's own targets).
set(CPACK_STRIP_FILES ON)
include(CPack)
