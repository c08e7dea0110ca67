# rig_sim: turntable and IMU emulator, scenarios, run recording. Uses the
# error model (rig_base) and the run and plan formats (rig_proto), never
# the solvers (the studies that solve emulated runs are rig_studies).
file(GLOB RIG_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rig_sim STATIC ${RIG_SIM_SOURCES})
target_include_directories(rig_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rig_sim PUBLIC rig_base rig_proto Threads::Threads)

# rig_sim_serve (`rigsim serve`) links rig_drivers / rig_proto, defined after
# sim/ in the top-level list: CMake resolves target names at generate time.
add_subdirectory(serve)

add_executable(rigsim tools/rigsim_main.cpp)
target_link_libraries(rigsim PRIVATE rig_sim rig_sim_serve CLI11::CLI11)
install(TARGETS rigsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
