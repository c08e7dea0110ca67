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
# rig::InputError and the strict TOML reader (TomlSection) are header-only in
# calib today; proto uses those headers, never the library. (The layering
# work moves them to rig_base; then these two lines go.)
target_include_directories(rig_proto PRIVATE ${PROJECT_SOURCE_DIR}/calib/include)
target_link_libraries(rig_proto PRIVATE Eigen3::Eigen PkgConfig::TOMLPP)
