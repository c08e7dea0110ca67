# rig_drivers: turntable, IMU source and GPIO interfaces and their
# implementations (Modbus, CAN transports, libgpiod, emulated). Knows no
# plan; links only rig_base and rig_proto.
file(GLOB RIG_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(RIG_DRIVERS_SOURCES)
  add_library(rig_drivers STATIC ${RIG_DRIVERS_SOURCES})
  target_include_directories(rig_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(rig_drivers PUBLIC rig_base rig_proto PkgConfig::MODBUS PkgConfig::GPIOD Threads::Threads)
else()
  add_library(rig_drivers INTERFACE)
  target_include_directories(rig_drivers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
endif()
