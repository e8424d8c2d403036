add_library(kerf_test_main STATIC support/test_main.cc support/test_env.cc)
target_include_directories(kerf_test_main PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(kerf_test_main PUBLIC GTest::gtest GTest::gmock PRIVATE kerf_warnings)
target_compile_definitions(kerf_test_main PRIVATE
  KERF_DEFAULT_SHARED_DATA="${KERF_SHARED_DATA_DIR}"
  KERF_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KERF_DEFAULT_BINARY_DIR="${PROJECT_BINARY_DIR}")

# One folder per area, each with its own CMakeLists (kerf_test(...)).
foreach(area core markers synth slam tracking reconstruct mapstore service client cli web install record)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
