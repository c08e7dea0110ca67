rig_add_gtest(proto_tests word_codec_test.cpp imu_can_test.cpp canopen_test.cpp)
target_link_libraries(proto_tests PRIVATE rig_proto)
