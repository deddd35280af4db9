# Every solver is one folder here and one tdctm_solver() line below. The folder's .cpp files
# join the tdctm_solvers library; the folder must define `void register_solver_NAME(Registry&)`
# (NAME with '+' and '-' as '_'), which the generated registry calls at start-up.
set(TDCTM_SOLVER_SOURCES "")
set(TDCTM_SOLVER_NAMES "")
macro(tdctm_solver name)
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  list(APPEND TDCTM_SOLVER_SOURCES ${_src})
  list(APPEND TDCTM_SOLVER_NAMES ${name})
endmacro()

# Sources of a solver folder whose registration is not written yet (work in progress).
macro(tdctm_solver_lib name)
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  list(APPEND TDCTM_SOLVER_SOURCES ${_src})
endmacro()

include(${CMAKE_CURRENT_SOURCE_DIR}/list.cmake)

set(_decl "")
set(_call "")
foreach(n IN LISTS TDCTM_SOLVER_NAMES)
  string(APPEND _decl "void register_solver_${n}(Registry&);\n")
  string(APPEND _call "  register_solver_${n}(r);\n")
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/registry_init.cpp.in ${CMAKE_BINARY_DIR}/generated/registry_init.cpp @ONLY)

add_library(tdctm_solvers STATIC ${TDCTM_SOLVER_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/versions.cpp
            ${CMAKE_BINARY_DIR}/generated/registry_init.cpp)
target_include_directories(tdctm_solvers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tdctm_solvers PUBLIC tdctm_core tdctm_ompl NLopt::nlopt_cxx Ceres::ceres PkgConfig::IPOPT)
include(GNUInstallDirs)
target_compile_definitions(tdctm_solvers PRIVATE TDCTM_SOURCE_DIR_STR="${CMAKE_SOURCE_DIR}"
                           TDCTM_INSTALLED_MODELS_STR="${CMAKE_INSTALL_FULL_DATADIR}/tdctm/models")
# OpenMP lets the network products of a DDPG update use ddpg:threads cores (fixed column
# splits: results identical for any thread count). Off by default at run time (1 thread).
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(tdctm_solvers PUBLIC OpenMP::OpenMP_CXX)
endif()
