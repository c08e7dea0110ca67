rig_add_gtest(proto_tests word_codec_test.cpp imu_can_test.cpp canopen_test.cpp socketcand_test.cpp
              dbc_test.cpp imu_dbc_test.cpp candump_test.cpp imu_dbc_encoder_test.cpp
              atomic_file_test.cpp)
target_link_libraries(proto_tests PRIVATE rig_proto)
target_compile_definitions(proto_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
