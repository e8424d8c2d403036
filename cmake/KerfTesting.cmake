# kerf_test(NAME SOURCES... LIBS ... LABEL unit|integration [TIMEOUT s] [SERIAL])
# SERIAL: ctest runs it alone (tests that load the machine on purpose, e.g.
# CPU hogs, would make timing-sensitive neighbours fail under -j).
# Tests find real data through KERF_SHARED_DATA (the STag codebooks, TSLAM maps)
# and write only below their own temporary folder. Only one variable goes
# through ENVIRONMENT: gtest_discover_tests splits list values, so the source
# and build folders are compiled into kerf_test_main, which also forces
# CYCLONEDDS_URI to the loopback configuration (tests/support/test_main.cc).
function(kerf_test name)
  cmake_parse_arguments(ARG "SERIAL" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    message(FATAL_ERROR "kerf_test(${name}): LABEL unit|integration is required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(KERF_SANITIZE)
    # ASan/UBSan run the same work 3-5 times slower.
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 4")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} kerf_test_main kerf_warnings)
  gtest_discover_tests(${name}
    PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${ARG_SERIAL}
               ENVIRONMENT "KERF_SHARED_DATA=${KERF_SHARED_DATA_DIR}"
    DISCOVERY_TIMEOUT 60)
endfunction()
