find_package(benchmark REQUIRED)
# One program per bench/bench_*.cpp; built by default, never run by the tests.
file(GLOB TDCTM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS TDCTM_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tdctm_solvers tdctm_core benchmark::benchmark)
endforeach()
