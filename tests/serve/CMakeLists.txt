# `rigsim serve` end to end (issue 6): the emulator as a subprocess on
# loopback, the project's drivers (ModbusTurntable, socketcand ImuSource)
# as the daemon uses them. Each test runs a few seconds of wall time.
rig_add_gtest(serve_tests serve_test.cpp)
target_link_libraries(serve_tests PRIVATE rig_drivers rig_sim)
target_compile_definitions(serve_tests PRIVATE RIG_SERVE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(serve_tests rigsim)
