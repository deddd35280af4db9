find_package(GTest REQUIRED)
include(GoogleTest)
# One executable per tests/test_*.cpp, each test discovered by ctest.
file(GLOB TDCTM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# Tests of solver folders not yet in solvers/list.cmake are skipped until their folder is.
set(TDCTM_TESTS_PENDING)
# The MPI tests run `mpirun`: only in a build with MPI.
if(NOT TDCTM_WITH_MPI)
  list(APPEND TDCTM_TESTS_PENDING test_mpi)
endif()
foreach(src IN LISTS TDCTM_TEST_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  if(name IN_LIST TDCTM_TESTS_PENDING)
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tdctm_solvers tdctm_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE TDCTM_BINARY="$<TARGET_FILE:tdctm>"
                             TDCTM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             TDCTM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(${name} tdctm)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()

# The reduced reproduction end to end (training, compare with every solver, figures, tables);
# about 3 minutes, so not run under the sanitizers (label "slow").
add_test(NAME Reproduce.Quick
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reproduce_quick.sh ${CMAKE_BINARY_DIR}/reproduce-quick)
set_tests_properties(Reproduce.Quick PROPERTIES ENVIRONMENT "TDCTM_BIN=$<TARGET_FILE:tdctm>"
                     TIMEOUT 900 LABELS slow)

# `cmake --install` into a staging root: the command, the shipped actors, the Python module.
add_test(NAME Install.IntoAStagingRoot
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_check.sh ${CMAKE_BINARY_DIR})
set_tests_properties(Install.IntoAStagingRoot PROPERTIES TIMEOUT 120)

# The HTML report compare writes, opened in headless Chromium (console, DOM and a screenshot).
add_test(NAME Report.OpensInHeadlessChromium
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_check.sh ${CMAKE_BINARY_DIR}/report-check)
set_tests_properties(Report.OpensInHeadlessChromium PROPERTIES ENVIRONMENT "TDCTM_BIN=$<TARGET_FILE:tdctm>"
                     TIMEOUT 300)
