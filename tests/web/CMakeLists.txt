# The workshop screen: its parts (unit), and kerfd serving it to a real
# headless Chromium and to hostile WebSocket clients (tests/web/*.py).
kerf_test(web_unit_test SOURCES web_unit_test.cc LIBS kerf_web kerf_service LABEL unit TIMEOUT 60)
target_link_libraries(web_unit_test PRIVATE nlohmann_json::nlohmann_json)

# The synthetic workshop (rendered clips + a store with the ground-truth
# map) and the DDS mesh reference, for the Python browser tests and bench.
add_executable(kerf-web-fixture web_fixture.cc)
target_link_libraries(kerf-web-fixture PRIVATE kerf_synth kerf_mapstore kerf_client CLI11::CLI11
                      nlohmann_json::nlohmann_json kerf_warnings)

# Python tests (Debian's /usr/bin/python3 with python3-selenium, -websocket,
# -numpy, -pil; Chromium and chromedriver from deploy/install-deps.sh). Each
# starts its own kerfd on its own DDS domain and stops within its budget.
function(kerf_web_pytest name file timeout)
  add_test(NAME ${name}
           COMMAND /usr/bin/python3 -u -m pytest -v -p no:cacheprovider -x --durations=0 ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  set_tests_properties(${name} PROPERTIES LABELS integration TIMEOUT ${timeout}
    ENVIRONMENT "KERF_BUILD_DIR=${PROJECT_BINARY_DIR};KERF_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endfunction()
kerf_web_pytest(web_browser_test test_web_browser.py 600)
kerf_web_pytest(web_robustness_test test_web_robustness.py 240)
kerf_web_pytest(web_security_test test_web_security.py 240)
