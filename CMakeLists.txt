cmake_minimum_required(VERSION 3.22)
project(closerange VERSION 0.1.0 LANGUAGES CXX)

option(CLOSERANGE_BUILD_TESTS "GoogleTest suite (ctest)" ON)
option(CLOSERANGE_BUILD_PYTHON "nanobind extension closerange._core" ON)
option(CLOSERANGE_BUILD_BENCH "C++ micro-benchmarks" ON)
option(CLOSERANGE_BUILD_FUZZ "libFuzzer harnesses of tests/fuzz (clang; own build dir: make fuzz)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# ccache, when installed, makes rebuilds (and builds in other checkouts) cheap.
find_program(CLOSERANGE_CCACHE ccache)
if(CLOSERANGE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CLOSERANGE_CCACHE})
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_package(Threads REQUIRED)

# The core: every stage of SPEC.md §1, one folder each under cpp/src and cpp/include.
file(GLOB_RECURSE CLOSERANGE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(closerange_core STATIC ${CLOSERANGE_SOURCES})
add_library(closerange::core ALIAS closerange_core)
target_include_directories(closerange_core
  PUBLIC ${PROJECT_SOURCE_DIR}/cpp/include
  PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
# OctoMap is linked statically so that our symbols never meet the OctoMap that
# Python packages (coal, pin) load into the same process.
target_include_directories(closerange_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
target_link_libraries(closerange_core
  PUBLIC Eigen3::Eigen octomap-static octomath-static
  PRIVATE urdfdom::urdfdom_model assimp::assimp Threads::Threads)
target_compile_options(closerange_core PRIVATE -Wall -Wextra -O3)

if(CLOSERANGE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB_RECURSE CLOSERANGE_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(closerange_tests ${CLOSERANGE_TESTS})
  target_include_directories(closerange_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp ${PROJECT_SOURCE_DIR}/cpp/src)
  target_link_libraries(closerange_tests PRIVATE closerange::core GTest::gtest_main)
  target_compile_definitions(closerange_tests PRIVATE
    CLOSERANGE_DATA_DIR="${PROJECT_SOURCE_DIR}/python/closerange/data"
    CLOSERANGE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  include(GoogleTest)
  gtest_discover_tests(closerange_tests DISCOVERY_TIMEOUT 60)
endif()

if(CLOSERANGE_BUILD_BENCH)
  file(GLOB CLOSERANGE_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  if(CLOSERANGE_BENCH_SOURCES)
    add_executable(closerange_bench ${CLOSERANGE_BENCH_SOURCES})
    target_link_libraries(closerange_bench PRIVATE closerange::core)
  endif()
endif()

if(CLOSERANGE_BUILD_PYTHON)
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
  find_package(nanobind CONFIG REQUIRED)
  file(GLOB CLOSERANGE_BINDINGS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/bindings/*.cpp)
  nanobind_add_module(_core NB_STATIC ${CLOSERANGE_BINDINGS})
  target_link_libraries(_core PRIVATE closerange::core)
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION closerange)
  else()
    # Development build: the extension lands beside the Python sources.
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/python/closerange)
  endif()
endif()

if(CLOSERANGE_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
