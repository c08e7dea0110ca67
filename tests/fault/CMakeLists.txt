# The fault matrix of issue 12 (ctest label `fault`): emulator + rigd as
# processes on loopback, each cell a short run faulted in one phase (a
# stall, a link gone or garbled through a proxy, rigd killed, a full disk,
# an e-stop while the table reconnects). setup.sh runs them in the
# ASan+UBSan tree only (`ctest -LE slow` there, `-LE fault` in Release).
add_executable(fault_tests fault_test.cpp)
target_link_libraries(fault_tests PRIVATE GTest::gtest GTest::gtest_main
                      nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fault_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(fault_tests rigd rigctl rigsim)
gtest_discover_tests(fault_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS fault)
