# rigd tests: config and protocol units, notify capture, systemd unit check,
# hardware-in-loop runs (emulator + rigd + rigctl as separate processes).
if(NOT TARGET rig_sim_serve)
  # sim/serve is not yet part of the sim build; build it here for the emulator fixture.
  add_subdirectory(${PROJECT_SOURCE_DIR}/sim/serve ${CMAKE_CURRENT_BINARY_DIR}/sim-serve)
endif()
add_executable(rig_hil_emulator hil_emulator.cpp)
target_link_libraries(rig_hil_emulator PRIVATE rig_sim_serve rig_sim)
