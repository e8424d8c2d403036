# The kerfd daemon: a thin main over kerf_service.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_executable(kerfd main.cc)
target_link_libraries(kerfd PRIVATE kerf_service kerf_service_engine kerf_web kerf_record kerf_reconstruct kerf_synth CLI11::CLI11 PkgConfig::SYSTEMD kerf_warnings)
target_compile_definitions(kerfd PRIVATE KERF_VERSION="${PROJECT_VERSION}")
install(TARGETS kerfd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
