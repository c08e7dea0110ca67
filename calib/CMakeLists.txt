# rig_calib: frames, error model, rig-run/1 I/O, navigator, alignment,
# dwell fitting, the systematic and separated solvers, calibration plans
# (equal-interval, plan files in TOML). Knows no sockets.
file(GLOB RIG_CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rig_calib STATIC ${RIG_CALIB_SOURCES})
target_include_directories(rig_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rig_calib PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::TOMLPP
                                       Threads::Threads)

file(GLOB RIGCAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
add_executable(rigcal ${RIGCAL_SOURCES})
target_link_libraries(rigcal PRIVATE rig_calib rig_sim CLI11::CLI11)
install(TARGETS rigcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
