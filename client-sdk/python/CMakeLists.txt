# The Python package `kerf` (pybind11 from Debian, Debian's /usr/bin/python3):
#   kerf/__init__.py   the API (Client, exceptions, offline helpers)
#   kerf/_client       the C++ client SDK (links libkerf_client only)
#   kerf/_offline      map files, calibration, TUM, eval poses (the engine's
#                      file code; imported on first use)
# The package is assembled in ${KERF_PYTHON_DIR}/kerf so tests and examples
# run from the build tree with PYTHONPATH=${KERF_PYTHON_DIR}; installed into
# Debian's dist-packages.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Debian's Python (python3-numpy, pybind11)")
find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
# The modules are built for this Python's ABI (cpython-3XY) only: the
# package depends on exactly this minor version (cmake/KerfPackage.cmake).
math(EXPR kerf_python_next_minor "${Python3_VERSION_MINOR} + 1")
set(KERF_PYTHON_DEB_DEPENDS
    "python3 (>= ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}), python3 (<< ${Python3_VERSION_MAJOR}.${kerf_python_next_minor}), python3-numpy"
    CACHE INTERNAL "the Debian dependencies of the Python package")

set(KERF_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "")
set(kerf_py_out ${KERF_PYTHON_DIR}/kerf)
set(KERF_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "where the kerf package is installed (relative to the prefix)")

# NO_EXTRAS: no LTO (a minute of linking on a busy 2-core machine for nothing
# measurable in a binding).
pybind11_add_module(kerf_py_client MODULE NO_EXTRAS client_module.cc)
target_link_libraries(kerf_py_client PRIVATE kerf_client kerf_warnings)
pybind11_add_module(kerf_py_offline MODULE NO_EXTRAS offline_module.cc)
target_link_libraries(kerf_py_offline PRIVATE kerf_mapformat kerf_core kerf_tracking kerf_warnings)
foreach(target kerf_py_client kerf_py_offline)
  string(REPLACE "kerf_py" "" module ${target})
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME ${module}
    CXX_VISIBILITY_PRESET hidden
    LIBRARY_OUTPUT_DIRECTORY ${kerf_py_out}
    # Installed: libkerf_client sits in the system library folder.
    INSTALL_RPATH "")
  install(TARGETS ${target} LIBRARY DESTINATION ${KERF_PYTHON_INSTALL_DIR}/kerf COMPONENT python)
endforeach()

configure_file(kerf/_version.py.in ${kerf_py_out}/_version.py @ONLY)
set(kerf_py_sources kerf/__init__.py)
foreach(f ${kerf_py_sources})
  configure_file(${f} ${KERF_PYTHON_DIR}/${f} COPYONLY)
endforeach()
install(FILES ${kerf_py_out}/__init__.py ${kerf_py_out}/_version.py
        DESTINATION ${KERF_PYTHON_INSTALL_DIR}/kerf COMPONENT python)
install(DIRECTORY examples/ DESTINATION ${KERF_DOC_DIR}/examples/python COMPONENT python
        FILES_MATCHING PATTERN "*.py")

if(KERF_BUILD_TESTS)
  # pytest against a real kerfd on loopback (tests/conftest.py starts it).
  add_test(NAME python_client_pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_client_pytest PROPERTIES
    LABELS integration TIMEOUT 240
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${KERF_PYTHON_DIR};KERF_BUILD_DIR=${PROJECT_BINARY_DIR};KERF_SOURCE_DIR=${PROJECT_SOURCE_DIR};KERF_SHARED_DATA=${KERF_SHARED_DATA_DIR};CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml")
endif()
