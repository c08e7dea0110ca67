rig_add_gtest(proto_tests word_codec_test.cpp imu_can_test.cpp canopen_test.cpp socketcand_test.cpp
              dbc_test.cpp imu_dbc_test.cpp)
target_link_libraries(proto_tests PRIVATE rig_proto)
# rig::InputError is header-only in calib today (rig/base after the layering work).
target_include_directories(proto_tests PRIVATE ${PROJECT_SOURCE_DIR}/calib/include)
target_link_libraries(proto_tests PRIVATE Eigen3::Eigen)
target_compile_definitions(proto_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
