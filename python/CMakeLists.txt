# The module lands in <build>/python/: PYTHONPATH=build/python python3 -c "import tdctm".
# `cmake --install build` puts it in Debian's python3 dist-packages (Python3_SITEARCH unless
# TDCTM_PYTHON_INSTALL_DIR says otherwise).
pybind11_add_module(tdctm_python module.cpp)
set_target_properties(tdctm_python PROPERTIES OUTPUT_NAME tdctm
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(tdctm_python PRIVATE tdctm_solvers tdctm_core)
set(TDCTM_PYTHON_INSTALL_DIR "${Python3_SITEARCH}" CACHE PATH "Where cmake --install puts the Python module")
install(TARGETS tdctm_python LIBRARY DESTINATION ${TDCTM_PYTHON_INSTALL_DIR})
if(TDCTM_BUILD_TESTS)
  # The pytest suite (python/tests) as one ctest test, so `ctest` (and scripts/test) runs it.
  add_test(NAME Python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.pytest PROPERTIES ENVIRONMENT "TDCTM_BUILD=${CMAKE_BINARY_DIR}"
                       TIMEOUT 300)
endif()
