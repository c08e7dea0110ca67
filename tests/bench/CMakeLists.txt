# Benchmarks (Google Benchmark): run by hand or by tests/bench/run.sh, never
# as pass/fail tests. One executable per *_bench.cpp, named after the file.
file(GLOB RIG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${RIG_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark rig_studies)
  target_compile_definitions(${name} PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(TARGET rig_drivers AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../../drivers/src)
    target_link_libraries(${name} PRIVATE rig_drivers)
  endif()
endforeach()
