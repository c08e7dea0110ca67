# libFuzzer harnesses (clang; configure with -DRIG_FUZZ=ON, see README.md
# "Fuzzing"): one executable fuzz_<name> per parser or decoder, seed corpus
# in corpus/<name>/, dictionary <name>.dict where one helps. The libraries
# are built with -fsanitize=fuzzer-no-link,address,undefined (top level);
# `ninja fuzzers` builds them all, run_all.sh runs them.

# The parsers' own source files and the drivers (config.cpp checks the
# transport strings) on rig_proto (run and plan files, rig_base's TOML and
# HOST:PORT readers), not the whole rig_calib / rig_daemon: instrumenting
# the solvers takes minutes. A parser that starts calling into another file
# fails to link here; add that file.
set(R ${PROJECT_SOURCE_DIR})
find_package(OpenSSL REQUIRED)  # config.cpp checks the TLS files (daemon/src/tls.cpp)
file(GLOB RIG_FUZZ_DRIVERS_SOURCES CONFIGURE_DEPENDS ${R}/drivers/src/*.cpp)
add_library(rig_fuzz_parsers STATIC
  ${RIG_FUZZ_DRIVERS_SOURCES}
  ${R}/daemon/src/config.cpp ${R}/daemon/src/plan_store.cpp ${R}/daemon/src/tls.cpp
  ${R}/daemon/src/control_server.cpp ${R}/calib/records/src/acceptance.cpp
  ${R}/daemon/src/http_request.cpp)
target_include_directories(rig_fuzz_parsers PUBLIC ${R}/drivers/include
                                                   ${R}/daemon/include ${R}/calib/records/include)
target_link_libraries(rig_fuzz_parsers PUBLIC rig_proto Eigen3::Eigen nlohmann_json::nlohmann_json
                                              PkgConfig::TOMLPP spdlog::spdlog Boost::boost
                                              PkgConfig::MODBUS PkgConfig::GPIOD OpenSSL::SSL Threads::Threads)

set(RIG_FUZZERS)
function(rig_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(RIG_FUZZERS ${RIG_FUZZERS} fuzz_${name} PARENT_SCOPE)
endfunction()

rig_add_fuzzer(socketcand rig_proto)
rig_add_fuzzer(gpio_tcp rig_proto)
rig_add_fuzzer(imu_can rig_proto)
rig_add_fuzzer(canopen rig_proto)
rig_add_fuzzer(modbus rig_proto)
rig_add_fuzzer(scpi rig_proto)
rig_add_fuzzer(dbc rig_proto)
rig_add_fuzzer(candump rig_proto)
rig_add_fuzzer(term_set rig_proto)
rig_add_fuzzer(control rig_fuzz_parsers)
rig_add_fuzzer(config rig_fuzz_parsers)
rig_add_fuzzer(plan rig_fuzz_parsers)
rig_add_fuzzer(run rig_fuzz_parsers)
rig_add_fuzzer(calibration rig_fuzz_parsers)
rig_add_fuzzer(acceptance rig_fuzz_parsers)
rig_add_fuzzer(http rig_fuzz_parsers)
# acceptance.json: its one source file from rig_calib, not the whole library.
rig_add_fuzzer(acceptance_json rig_proto)
target_sources(fuzz_acceptance_json PRIVATE ${R}/calib/src/acceptance_file.cpp)
target_include_directories(fuzz_acceptance_json PRIVATE ${R}/calib/include)
target_link_libraries(fuzz_acceptance_json PRIVATE nlohmann_json::nlohmann_json)
# rigcal design's table, targets and budget: their one source file from rig_calib.
rig_add_fuzzer(design rig_proto)
target_sources(fuzz_design PRIVATE ${R}/calib/src/design_files.cpp)
target_include_directories(fuzz_design PRIVATE ${R}/calib/include)
add_custom_target(fuzzers DEPENDS ${RIG_FUZZERS})
