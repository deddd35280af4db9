cmake_minimum_required(VERSION 3.25)
project(tdctm VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Eigen's float speed on this class of CPU comes from AVX-512/AVX2 code paths (about 4.5x on
# small float matrix products), so local builds use -march=native. Portable binaries: OFF.
option(TDCTM_NATIVE "Compile for the building machine's CPU (-march=native)" ON)
option(TDCTM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TDCTM_BUILD_BENCH "Build the Google Benchmark programs under bench/" ON)
option(TDCTM_BUILD_TESTS "Build the GoogleTest suite under tests/" ON)
# The Python module (python/, pybind11 from Debian's pybind11-dev): built when pybind11 and
# Python's headers are found, never under the sanitizers (python3 itself is not instrumented).
option(TDCTM_PYTHON "Build the Python module tdctm (pybind11)" ON)
# MPI (Debian's OpenMPI): `mpirun -n N tdctm compare` shares the work over N ranks
# (harness/mpi.hpp). Built when found, never under the sanitizers (OpenMPI is not instrumented
# and its start-up reports leaks); without it the build and every command stay as they are.
option(TDCTM_MPI "Share tdctm compare over MPI ranks (OpenMPI)" ON)

if(TDCTM_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(TDCTM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
set(TDCTM_WITH_PYTHON OFF)
if(TDCTM_PYTHON AND NOT TDCTM_SANITIZE)
  # Debian's python3 (where python3-numpy and python3-pytest live), not a pyenv on the PATH.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    set(TDCTM_WITH_PYTHON ON)
    # The static core libraries are linked into the module, a shared object.
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  else()
    message(STATUS "tdctm: no pybind11 or Python headers; the Python module is not built")
  endif()
endif()
set(TDCTM_WITH_MPI OFF)
if(TDCTM_MPI AND NOT TDCTM_SANITIZE)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(TDCTM_WITH_MPI ON)
  else()
    message(STATUS "tdctm: no MPI (libopenmpi-dev); compare runs as one process")
  endif()
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(toml11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
# Debian's OMPL 1.5.2 config gives variables (OMPL_INCLUDE_DIRS, OMPL_LIBRARIES), not a target.
find_package(ompl REQUIRED)
# NLopt's C++ library has its own config under cmake/nlopt_cxx; the plain one is the C API.
find_package(NLopt REQUIRED CONFIG PATHS /usr/lib/x86_64-linux-gnu/cmake/nlopt_cxx NO_DEFAULT_PATH)
find_package(Ceres REQUIRED)
# Ipopt ships only a pkg-config file (which also supplies the -DHAVE_CSTDDEF its headers need).
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_library(tdctm_ompl INTERFACE)
target_include_directories(tdctm_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
target_link_libraries(tdctm_ompl INTERFACE ${OMPL_LIBRARIES})

# Version and commit, refreshed at every build (not only at configure time).
add_custom_target(tdctm_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/tdctm/version_info.hpp
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/tdctm/version_info.hpp)

file(GLOB_RECURSE TDCTM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
list(FILTER TDCTM_CORE_SOURCES EXCLUDE REGEX "/src/cli/")
add_library(tdctm_core STATIC ${TDCTM_CORE_SOURCES})
add_dependencies(tdctm_core tdctm_version)
target_include_directories(tdctm_core PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(tdctm_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json toml11::toml11
                      SQLite::SQLite3 Threads::Threads)
target_compile_definitions(tdctm_core PUBLIC TDCTM_CXX_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
if(TDCTM_WITH_MPI)
  # Only src/harness/mpi.cpp sees MPI's headers; everything links its library.
  get_target_property(TDCTM_MPI_INCLUDES MPI::MPI_CXX INTERFACE_INCLUDE_DIRECTORIES)
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/harness/mpi.cpp PROPERTIES
                              INCLUDE_DIRECTORIES "${TDCTM_MPI_INCLUDES}"
                              COMPILE_DEFINITIONS "TDCTM_HAVE_MPI;OMPI_SKIP_MPICXX=1;MPICH_SKIP_MPICXX=1")
  target_link_libraries(tdctm_core PUBLIC $<LINK_ONLY:MPI::MPI_CXX>)
endif()

# Solvers: one folder each, listed in solvers/CMakeLists.txt (one line per solver).
add_subdirectory(solvers)
# The registry (core) calls every solver's registration (solvers): a cycle of static
# libraries, which CMake resolves by repeating both on the link line.
target_link_libraries(tdctm_core PUBLIC tdctm_solvers)
set_property(TARGET tdctm_core PROPERTY LINK_INTERFACE_MULTIPLICITY 3)
set_property(TARGET tdctm_solvers PROPERTY LINK_INTERFACE_MULTIPLICITY 3)

file(GLOB TDCTM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.cpp)
add_executable(tdctm ${TDCTM_CLI_SOURCES})
# Ipopt's MUMPS (libdmumps_seq) defines stub MPI functions of its own (its MPI_Comm_rank
# says 0 on every rank): OpenMPI's library is named first, before the objects (as a link
# option, which CMake does not move), so that the dynamic linker binds MPI_* to it
# (harness/mpi.cpp checks the rank against the launcher's).
if(TDCTM_WITH_MPI)
  target_link_options(tdctm PRIVATE "LINKER:--no-as-needed" ${MPI_mpi_LIBRARY} "LINKER:--as-needed")
endif()
target_link_libraries(tdctm PRIVATE tdctm_solvers tdctm_core CLI11::CLI11)
include(GNUInstallDirs)
# Where `compare` and `report` find the drawing scripts: the source tree's, else the installed.
target_compile_definitions(tdctm PRIVATE TDCTM_SOURCE_DIR_STR="${CMAKE_SOURCE_DIR}"
                           TDCTM_INSTALLED_SCRIPTS_STR="${CMAKE_INSTALL_FULL_DATADIR}/tdctm/scripts")

# `cmake --install build`: the tdctm command, the shipped actors (found by an installed tdctm
# when the source tree is not there) and the Python module (python/CMakeLists.txt).
install(TARGETS tdctm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/results/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tdctm/models
        FILES_MATCHING PATTERN "*.actor")
install(PROGRAMS ${CMAKE_SOURCE_DIR}/scripts/plot.py ${CMAKE_SOURCE_DIR}/scripts/report.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tdctm/scripts)

if(TDCTM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TDCTM_WITH_PYTHON)
  add_subdirectory(python)
endif()
if(TDCTM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
