# rig_sim_serve: the emulator side of the wires (`rigsim serve`): a Modbus
# TCP/RTU slave answering proto/modbus-turntable.md over an emulated table,
# an IMU publisher (proto/imu-can.md) on CAN transports, a socketcand server,
# and the rig::sim emulator behind them (emulated_rig.h).
file(GLOB RIG_SIM_SERVE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rig_sim_serve STATIC ${RIG_SIM_SERVE_SOURCES})
target_include_directories(rig_sim_serve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rig_sim_serve PUBLIC rig_sim rig_drivers rig_proto rig_base CLI11::CLI11
                      PkgConfig::MODBUS Threads::Threads)
