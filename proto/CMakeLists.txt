# rig_proto: wire formats (Modbus register map, IMU CAN frames, control
# protocol) as code that encodes/decodes them; documented in proto/*.md.
file(GLOB RIG_PROTO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(RIG_PROTO_SOURCES)
  add_library(rig_proto STATIC ${RIG_PROTO_SOURCES})
  target_include_directories(rig_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
else()
  add_library(rig_proto INTERFACE)
  target_include_directories(rig_proto INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
endif()
