rig_add_gtest(calib_tests
  navigator_test.cpp
  dwell_fit_test.cpp
  observation_test.cpp
  solver_test.cpp
  run_format_test.cpp
  foreign_runs_test.cpp
  emulated_run_test.cpp
  plan_test.cpp
  run_quality_test.cpp
  plan_observation_test.cpp
  plan_covariance_test.cpp
  design_files_test.cpp
  allan_test.cpp
  report_html_test.cpp
  extended_terms_test.cpp
  kalman_covariance_test.cpp)
target_link_libraries(calib_tests PRIVATE rig_calib rig_sim)
# The Kalman estimator and the Cramer-Rao bound (own executable: one Eigen-heavy file).
# Label slow: whole-run filters, minutes each under the sanitizers (the
# Release tree runs them).
add_executable(kalman_tests kalman_test.cpp)
target_link_libraries(kalman_tests PRIVATE rig_calib rig_studies rig_sim GTest::gtest
                                           GTest::gtest_main)
target_compile_definitions(kalman_tests PRIVATE RIG_TEST_DATA_DIR="${RIG_TEST_DATA_DIR}"
                                                RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
gtest_discover_tests(kalman_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS slow)

# The HTML report in headless Chromium (screenshot, DOM, console): Release
# tree only (label slow: tens of seconds on a loaded host).
add_test(NAME calib_report_chromium
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report_chromium.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
                 ${RIG_TEST_DATA_DIR}/report)
set_tests_properties(calib_report_chromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120
                                                     LABELS "slow;chromium")
