# Driver tests. Those that need the emulator's side of the wires
# (rig_sim_serve, sim/serve) are built once sim/CMakeLists.txt adds it.
if(NOT TARGET rig_sim_serve)
  rig_add_gtest(drivers_tests transport_spec_test.cpp gpio_test.cpp)
  target_link_libraries(drivers_tests PRIVATE rig_drivers)
  return()
endif()
rig_add_gtest(drivers_tests transport_spec_test.cpp imu_source_test.cpp modbus_test.cpp
              socketcand_test.cpp gpio_test.cpp)
target_link_libraries(drivers_tests PRIVATE rig_drivers rig_sim_serve)
# Independent clients: python3-can's socketcand interface decoding per imu.dbc,
# mbpoll reading the register map. Both use loopback only and time out.
add_executable(rig_serve_fixture serve_fixture.cpp)
target_link_libraries(rig_serve_fixture PRIVATE rig_sim_serve)
add_test(NAME drivers_python_socketcand_dbc
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_socketcand_dbc.py
                 $<TARGET_FILE:rig_serve_fixture> ${CMAKE_SOURCE_DIR}/proto/imu.dbc)
set_tests_properties(drivers_python_socketcand_dbc PROPERTIES TIMEOUT 60)
add_test(NAME drivers_mbpoll_register_map
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mbpoll_register_map.sh $<TARGET_FILE:rig_serve_fixture>)
set_tests_properties(drivers_mbpoll_register_map PROPERTIES TIMEOUT 60)
