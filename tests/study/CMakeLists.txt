# Study commands (rigcal montecarlo / compare / navtest), the static
# navigation test, the Monte-Carlo engine and the figure writer.
set(RIGCAL_TOOLS_DIR ${PROJECT_SOURCE_DIR}/calib/tools)
rig_add_gtest(study_tests navtest_test.cpp figures_test.cpp study_cli_test.cpp compare_test.cpp
              design_cli_test.cpp)
target_include_directories(study_tests PRIVATE ${RIGCAL_TOOLS_DIR})
target_link_libraries(study_tests PRIVATE rig_studies nlohmann_json::nlohmann_json)
target_compile_definitions(study_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(study_tests rigcal)

# Statistical Monte-Carlo check: minutes under the sanitizers, so labelled
# `slow` (exclude with ctest -LE slow).
add_executable(study_slow_tests montecarlo_slow_test.cpp plan_covariance_mc_test.cpp)
target_link_libraries(study_slow_tests PRIVATE rig_studies GTest::gtest GTest::gtest_main)
target_compile_definitions(study_slow_tests PRIVATE RIG_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
gtest_discover_tests(study_slow_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1800 LABELS slow)

# The quality gate of rigcal solve against honest emulated runs with bias
# instability (minutes: 80 paper runs), labelled `slow`.
add_executable(quality_slow_tests quality_slow_test.cpp)
target_link_libraries(quality_slow_tests PRIVATE rig_calib rig_sim GTest::gtest GTest::gtest_main)
gtest_discover_tests(quality_slow_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1800 LABELS slow)
