# Installation: the .deb in a throw-away root (deb_package_test.sh) and the
# start-up of the light commands is measured by bench/install (not asserted).
add_test(NAME install_deb_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deb_package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install_deb_package PROPERTIES LABELS integration TIMEOUT 400
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml")
