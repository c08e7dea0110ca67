# Real SocketCAN (issue 6): vcan_test streams IMU samples between two raw
# sockets on vcan0; run_vcan_qemu.sh boots Debian's kernel in qemu (this
# machine has no AF_CAN), creates vcan0 and runs vcan_test with candump as
# the peer. The script exits 77 (skipped) only where qemu cannot start.
add_executable(vcan_test vcan_test.cpp)
target_link_libraries(vcan_test PRIVATE rig_sim_serve)
# --fd 1 sends rig-imu-canfd/1; its DBC and map are built in.
file(READ ${PROJECT_SOURCE_DIR}/proto/imu-fd.dbc RIG_IMU_FD_DBC)
file(READ ${PROJECT_SOURCE_DIR}/proto/imu-fd-map.toml RIG_IMU_FD_MAP)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PROJECT_SOURCE_DIR}/proto/imu-fd.dbc ${PROJECT_SOURCE_DIR}/proto/imu-fd-map.toml)
configure_file(imu_fd_layout.h.in ${CMAKE_CURRENT_BINARY_DIR}/imu_fd_layout.h @ONLY)
target_include_directories(vcan_test PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
# The same check on the in-process bus: no kernel CAN needed.
add_test(NAME vcan_test_virtual_bus
         COMMAND vcan_test --tx virtual:vcan-test --rx virtual:vcan-test --time-scale 0)
set_tests_properties(vcan_test_virtual_bus PROPERTIES TIMEOUT 60)
add_test(NAME vcan_test_virtual_bus_fd
         COMMAND vcan_test --tx virtual:vcan-fd --rx virtual:vcan-fd --time-scale 0 --fd 1)
set_tests_properties(vcan_test_virtual_bus_fd PROPERTIES TIMEOUT 60)
add_test(NAME vcan_qemu_socketcan
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_qemu.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/vcan_test)
set_tests_properties(vcan_qemu_socketcan PROPERTIES SKIP_RETURN_CODE 77 LABELS qemu TIMEOUT 400)
# The same at 2 kHz on CAN FD (vcan0 at MTU 72): one FD frame a sample,
# candump -L must log every one of them as an FD line.
add_test(NAME vcan_qemu_socketcan_fd
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_qemu.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/vcan_test
                 --fd 1 --samples 10000 --rate 2000)
set_tests_properties(vcan_qemu_socketcan_fd PROPERTIES SKIP_RETURN_CODE 77 LABELS qemu TIMEOUT 400)
# CANopen turntable on vcan0 in qemu (issue 8): rigd runs the full plan against
# rigsim serve's CiA 402 drives, IMU on the same bus; candump must show NMT,
# SYNC, PDO and heartbeat traffic (tests/can/canopen_vcan_guest.sh).
add_test(NAME vcan_qemu_canopen_hil
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_qemu.sh --canopen-hil
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(vcan_qemu_canopen_hil PROPERTIES SKIP_RETURN_CODE 77 LABELS "qemu;slow"
                     TIMEOUT 900 ENVIRONMENT RIG_QEMU_TIMEOUT=840)
# rigd itself at 2 kHz on CAN FD in qemu (issue 16): rigsim serve sends the
# IMU as rig-imu-canfd/1 on vcan0 in real time, rigd reads it through
# proto/imu-fd.dbc and its map over a two-step plan; imu.csv must hold every
# sample of its span, rigd count no gap, candump log every sample with no
# counter gap (tests/can/imu_fd_vcan_guest.sh).
add_test(NAME vcan_qemu_rigd_imu_fd
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_qemu.sh --imu-fd-hil
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(vcan_qemu_rigd_imu_fd PROPERTIES SKIP_RETURN_CODE 77 LABELS "qemu;slow"
                     TIMEOUT 600 ENVIRONMENT RIG_QEMU_TIMEOUT=540)
