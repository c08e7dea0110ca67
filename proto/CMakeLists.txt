# rig_proto: wire and file formats as code that encodes/decodes them,
# documented in proto/*.md: the Modbus register map, IMU CAN frames,
# CANopen, rig-gpio/1, socketcand, the rig-run/1 run directory and
# rig-calibration/1 file (run_format.h), plan files (plan.h). Links only
# rig_base.
add_subdirectory(base)
file(GLOB RIG_PROTO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rig_proto STATIC ${RIG_PROTO_SOURCES})
target_include_directories(rig_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rig_proto PUBLIC rig_base nlohmann_json::nlohmann_json)
