# Native extensions of dlc, built by scikit-build-core (pip install -e . / make setup).
cmake_minimum_required(VERSION 3.18...3.31)
project(dlc_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(Threads REQUIRED)
if(NOT nanobind_DIR)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_DIR)
endif()
find_package(nanobind CONFIG REQUIRED)

# Octree neighbour search -> dlc/_octree.*.so
nanobind_add_module(_octree NB_STATIC native/octree/bindings.cpp native/octree/octree.cpp)
target_link_libraries(_octree PRIVATE Threads::Threads)
if(MSVC)
  target_compile_options(_octree PRIVATE /O2 /fp:precise)
else()
  # no FMA contraction: distances must round exactly like numpy's (see octree.hpp)
  target_compile_options(_octree PRIVATE -O3 -ffp-contract=off -fno-math-errno)
endif()
option(DLC_NATIVE_ARCH "Tune the native code for the building CPU (not portable)" OFF)
if(DLC_NATIVE_ARCH AND NOT MSVC)
  target_compile_options(_octree PRIVATE -march=native)
endif()
install(TARGETS _octree LIBRARY DESTINATION dlc)

# The Hydra config tree ships inside the wheel (dlc/configs), so an installed package finds it
# through dlc.config_path.config_dir() outside the checkout too.
install(DIRECTORY configs/ DESTINATION dlc/configs)
