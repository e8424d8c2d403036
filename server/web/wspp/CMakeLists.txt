# The web server's HTTP + WebSocket transport: websocketpp 0.8 + standalone
# asio (+ OpenSSL for TLS) from Debian. Its own target because websocketpp
# 0.8's headers are not valid C++20: this one file is compiled as C++17
# behind server/web/http_transport.h (standard types only).
find_package(OpenSSL REQUIRED)
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp REQUIRED)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
add_library(kerf_web_wspp STATIC wspp_transport.cc)
set_target_properties(kerf_web_wspp PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(kerf_web_wspp PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(kerf_web_wspp SYSTEM PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
target_compile_definitions(kerf_web_wspp PRIVATE ASIO_STANDALONE)
target_link_libraries(kerf_web_wspp PRIVATE kerf_warnings OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
