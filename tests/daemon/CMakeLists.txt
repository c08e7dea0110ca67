# rigd tests: config and protocol units, notify capture, systemd unit check,
# hardware-in-loop runs (emulator + rigd + rigctl as separate processes).
# The emulated rig is `rigsim serve --scenario paper` (real emulator physics).

rig_add_gtest(daemon_tests config_test.cpp protocol_test.cpp report_test.cpp control_test.cpp
              tls_test.cpp plan_dir_test.cpp run_solve_test.cpp log_test.cpp run_records_test.cpp
              http_test.cpp rest_level_test.cpp)
target_link_libraries(daemon_tests PRIVATE rig_daemon)
target_compile_definitions(daemon_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(daemon_tests rigd rigctl rigsim)

rig_add_gtest(daemon_notify_tests notify_test.cpp)
target_link_libraries(daemon_notify_tests PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(daemon_notify_tests rigd rigsim)

# What an operator sees around a restart: rigd + emulator + rigctl (seconds).
rig_add_gtest(daemon_operator_tests operator_test.cpp)
target_link_libraries(daemon_operator_tests PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(daemon_operator_tests rigd rigctl rigsim)

# rigd's CPU share idle with the rig connected over 60 s, against the
# emulator at time scale 1: a check of an optimised build (Release only).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_executable(daemon_idle_cpu_check idle_cpu_check.cpp)
  target_link_libraries(daemon_idle_cpu_check PRIVATE nlohmann_json::nlohmann_json GTest::gtest
                                                      GTest::gtest_main)
  target_compile_definitions(daemon_idle_cpu_check PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(daemon_idle_cpu_check rigd rigsim)
  gtest_discover_tests(daemon_idle_cpu_check DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180 LABELS slow)
endif()

# Hardware-in-loop: emulator + rigd + rigctl processes; tens of seconds each.
add_executable(daemon_hil_tests hil_test.cpp)
target_link_libraries(daemon_hil_tests PRIVATE rig_calib GTest::gtest GTest::gtest_main)
target_compile_definitions(daemon_hil_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                                   RIG_TEST_DATA_DIR="${RIG_TEST_DATA_DIR}"
                                                   RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(daemon_hil_tests rigd rigctl rigsim rigcal)
gtest_discover_tests(daemon_hil_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180 LABELS slow)

add_test(NAME daemon_systemd_verify
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_verify.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(daemon_systemd_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)

add_test(NAME daemon_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(daemon_install PROPERTIES TIMEOUT 60)

# CANopen turntable (issue 8): rigsim serve's CiA 402 drives + rigd (+ rigctl).
# Fast: configuration and start-up errors. Slow: the full plan and faults mid-run.
rig_add_gtest(canopen_daemon_tests canopen_daemon_test.cpp)
target_link_libraries(canopen_daemon_tests PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(canopen_daemon_tests rigd rigsim)
add_executable(canopen_hil_tests canopen_hil_test.cpp)
target_link_libraries(canopen_hil_tests PRIVATE rig_calib GTest::gtest GTest::gtest_main)
target_compile_definitions(canopen_hil_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(canopen_hil_tests rigd rigctl rigsim rigcal)
gtest_discover_tests(canopen_hil_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240 LABELS slow)

# SCPI turntable (issue 13): rigsim serve's SCPI table + rigd + rigctl, the full plan.
add_executable(scpi_hil_tests scpi_hil_test.cpp)
target_link_libraries(scpi_hil_tests PRIVATE rig_calib GTest::gtest GTest::gtest_main)
target_compile_definitions(scpi_hil_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(scpi_hil_tests rigd rigctl rigsim)
gtest_discover_tests(scpi_hil_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240 LABELS slow)

# The read-only HTTP page in headless Chromium (emulator + rigd + a run):
# label slow, the Release tree runs it.
add_executable(daemon_http_chromium_tests http_chromium_test.cpp)
target_link_libraries(daemon_http_chromium_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest
                                                         GTest::gtest_main)
target_compile_definitions(daemon_http_chromium_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(daemon_http_chromium_tests rigd rigctl rigsim)
gtest_discover_tests(daemon_http_chromium_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 LABELS "slow;chromium")
# GCC 12 at -O1 with the sanitizers warns falsely that libstdc++'s <regex>
# may use an uninitialised std::function: off for the three tests that use
# <regex>, in that tree only (Release keeps the warning).
if(RIG_SANITIZE)
  foreach(t daemon_operator_tests canopen_hil_tests scpi_hil_tests)
    target_compile_options(${t} PRIVATE -Wno-maybe-uninitialized)
  endforeach()
endif()
