# rig_studies: studies of the calibration itself, which feed emulated runs
# to the solvers -- the Monte-Carlo study (emulate, solve, error statistics)
# and the static navigation test of a calibration. They link the emulator
# (rig_sim) and the solvers (rig_calib), which know nothing of each other.
#
# Why in calib/studies: they answer calibration questions (how well does
# the plan and solver estimate the 21 terms, does the result navigate) and
# are run by rigcal's study commands; the emulator is only their input.
file(GLOB RIG_STUDIES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rig_studies STATIC ${RIG_STUDIES_SOURCES})
target_include_directories(rig_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rig_studies PUBLIC rig_calib rig_sim Threads::Threads)
