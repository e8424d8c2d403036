# The C# binding (P/Invoke over kerf_client.h) and its example, built with
# Debian's Mono compiler (mono-mcs) and run against a live kerfd in the tests.
find_program(KERF_MCS mcs)
find_program(KERF_MONO mono)
if(NOT KERF_MCS OR NOT KERF_MONO)
  message(STATUS "mcs/mono not found: the C# binding is not built (apt-get install mono-mcs)")
  return()
endif()
set(kerf_cs_out ${CMAKE_CURRENT_BINARY_DIR})
add_custom_command(OUTPUT ${kerf_cs_out}/Kerf.dll
  COMMAND ${KERF_MCS} -nologo -warnaserror -target:library -out:${kerf_cs_out}/Kerf.dll
          ${CMAKE_CURRENT_SOURCE_DIR}/Kerf.cs
  DEPENDS Kerf.cs VERBATIM)
add_custom_command(OUTPUT ${kerf_cs_out}/KerfExample.exe
  COMMAND ${KERF_MCS} -nologo -warnaserror -r:${kerf_cs_out}/Kerf.dll
          -out:${kerf_cs_out}/KerfExample.exe ${CMAKE_CURRENT_SOURCE_DIR}/examples/KerfExample.cs
  DEPENDS ${kerf_cs_out}/Kerf.dll examples/KerfExample.cs VERBATIM)
add_custom_target(kerf_csharp ALL DEPENDS ${kerf_cs_out}/Kerf.dll ${kerf_cs_out}/KerfExample.exe kerf_client)
install(FILES ${kerf_cs_out}/Kerf.dll Kerf.cs examples/KerfExample.cs
        DESTINATION ${KERF_DOC_DIR}/examples/csharp)

if(KERF_BUILD_TESTS)
  # The example against a real kerfd (poses, a mesh, a refused request).
  add_test(NAME client_csharp_example
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/client/with_kerfd.py
            --kerfd $<TARGET_FILE:kerfd> --domain 78
            --expect "^pose drill beam-7 seq" --expect "^mesh beam-7 v[0-9]+: 8 vertices, 12 triangles"
            --expect "^cached meshes: .*beam-7"
            --expect "^refused as expected: relocalize: tool_id: unknown_tool"
            --expect "^server kerfd-test"
            -- ${KERF_MONO} ${kerf_cs_out}/KerfExample.exe --domain 78 --tool drill --beam beam-7)
  set_tests_properties(client_csharp_example PROPERTIES LABELS integration TIMEOUT 120
    ENVIRONMENT "LD_LIBRARY_PATH=$<TARGET_FILE_DIR:kerf_client>;CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml")
endif()
