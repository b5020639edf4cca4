cmake_minimum_required(VERSION 3.22)
project(closerange VERSION 0.1.0 LANGUAGES CXX)

option(CLOSERANGE_BUILD_TESTS "GoogleTest suite (ctest)" ON)
option(CLOSERANGE_BUILD_PYTHON "nanobind extension closerange._core" ON)
option(CLOSERANGE_BUILD_BENCH "C++ micro-benchmarks" ON)
option(CLOSERANGE_BUILD_FUZZ "libFuzzer harnesses of tests/fuzz (clang; own build dir: make fuzz)" OFF)
set(CLOSERANGE_SANITIZE "" CACHE STRING
  "Sanitizers for every target (-fsanitize=...): address,undefined | thread | empty for none")
set(CLOSERANGE_PYTHON_DIR "${PROJECT_SOURCE_DIR}/python/closerange" CACHE PATH
  "Development builds: where the extension _core lands (a sanitizer build puts it in its own build folder)")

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
if(CLOSERANGE_SANITIZE)
  # Every target of this project, the tests and the extension included; a failed check aborts
  # (no recovery), so a test run that passes saw no error.
  add_compile_options(-fsanitize=${CLOSERANGE_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${CLOSERANGE_SANITIZE})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_package(Threads REQUIRED)

# Warnings of every target built here (the headers of Eigen, OctoMap, nanobind and GoogleTest are
# system headers: theirs are not ours). CLOSERANGE_WERROR makes them errors (make lint, CI).
option(CLOSERANGE_WERROR "Treat warnings as errors" OFF)
function(closerange_warnings target)
  # The one exception, where warnings are errors: GCC 12 reports -Wrestrict falsely inside libstdc++'s
  # string operator+ at -O2/-O3 (GCC bug 105329), in code that is not ours.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
    $<$<BOOL:${CLOSERANGE_WERROR}>:-Werror>
    $<$<AND:$<BOOL:${CLOSERANGE_WERROR}>,$<CXX_COMPILER_ID:GNU>>:-Wno-restrict>)
endfunction()

# The core: every stage of SPEC.md §1, one folder each under cpp/src and cpp/include.
file(GLOB_RECURSE CLOSERANGE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(closerange_core STATIC ${CLOSERANGE_SOURCES})
add_library(closerange::core ALIAS closerange_core)
set_target_properties(closerange_core PROPERTIES EXPORT_NAME core OUTPUT_NAME closerange)
target_include_directories(closerange_core
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
# OctoMap is linked statically so that our symbols never meet the OctoMap that
# Python packages (coal, pin) load into the same process.
target_include_directories(closerange_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_include_directories(closerange_core SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(closerange_core
  PUBLIC Eigen3::Eigen octomap-static octomath-static
  PRIVATE urdfdom::urdfdom_model assimp::assimp Threads::Threads)
closerange_warnings(closerange_core)

# C++ consumers (a ROS 2 node): `find_package(closerange)` and `closerange::core` from an install
# (cmake --install BUILD --prefix PREFIX). The wheel installs only the Python package.
if(NOT SKBUILD)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS closerange_core EXPORT closerangeTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/cpp/include/closerange DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(CLOSERANGE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/closerange)
  install(EXPORT closerangeTargets NAMESPACE closerange:: DESTINATION ${CLOSERANGE_CMAKE_DIR})
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/closerangeConfig.cmake.in
    ${PROJECT_BINARY_DIR}/closerangeConfig.cmake INSTALL_DESTINATION ${CLOSERANGE_CMAKE_DIR} PATH_VARS CMAKE_INSTALL_DATADIR)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/closerangeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/closerangeConfig.cmake ${PROJECT_BINARY_DIR}/closerangeConfigVersion.cmake
    DESTINATION ${CLOSERANGE_CMAKE_DIR})
  # The built-in robot and default setup, for examples and nodes that start from them.
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/python/closerange/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/closerange)
endif()

if(CLOSERANGE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB_RECURSE CLOSERANGE_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(closerange_tests ${CLOSERANGE_TESTS})
  target_include_directories(closerange_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp ${PROJECT_SOURCE_DIR}/cpp/src)
  target_link_libraries(closerange_tests PRIVATE closerange::core GTest::gtest_main)
  closerange_warnings(closerange_tests)
  target_compile_definitions(closerange_tests PRIVATE
    CLOSERANGE_DATA_DIR="${PROJECT_SOURCE_DIR}/python/closerange/data"
    CLOSERANGE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  include(GoogleTest)
  gtest_discover_tests(closerange_tests DISCOVERY_TIMEOUT 60)
  # The pipeline's tests alone (they run sensors on two threads): what `make test-tsan` builds.
  file(GLOB CLOSERANGE_PIPELINE_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cpp/pipeline/*.cpp)
  add_executable(closerange_pipeline_tests EXCLUDE_FROM_ALL ${CLOSERANGE_PIPELINE_TESTS})
  target_include_directories(closerange_pipeline_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp ${PROJECT_SOURCE_DIR}/cpp/src)
  target_link_libraries(closerange_pipeline_tests PRIVATE closerange::core GTest::gtest_main)
  target_compile_definitions(closerange_pipeline_tests PRIVATE
    CLOSERANGE_DATA_DIR="${PROJECT_SOURCE_DIR}/python/closerange/data"
    CLOSERANGE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
endif()

if(CLOSERANGE_BUILD_BENCH)
  file(GLOB CLOSERANGE_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  if(CLOSERANGE_BENCH_SOURCES)
    add_executable(closerange_bench ${CLOSERANGE_BENCH_SOURCES})
    target_link_libraries(closerange_bench PRIVATE closerange::core)
    closerange_warnings(closerange_bench)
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
  closerange_warnings(_core)
  # nanobind's headers are third-party: system headers, as Eigen's (-isystem wins over -I).
  target_include_directories(_core SYSTEM PRIVATE ${NB_DIR}/include ${NB_DIR}/ext/robin_map/include)
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION closerange)
    set(CLOSERANGE_STUB_DIR ${PROJECT_BINARY_DIR}/stubs)
  else()
    # Development build: the extension lands beside the Python sources.
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CLOSERANGE_PYTHON_DIR})
    set(CLOSERANGE_STUB_DIR ${CLOSERANGE_PYTHON_DIR})
  endif()
  # Type stubs (_core.pyi, beside py.typed) from the built module, imported on its own so that the
  # package's Python dependencies need not be installed at build time. Not for sanitizer builds:
  # their module cannot be imported without the sanitizer runtime preloaded.
  if(NOT CLOSERANGE_SANITIZE)
    nanobind_add_stub(_core_stub MODULE _core OUTPUT ${CLOSERANGE_STUB_DIR}/_core.pyi
      PYTHON_PATH $<TARGET_FILE_DIR:_core> DEPENDS _core)
    if(SKBUILD)
      install(FILES ${CLOSERANGE_STUB_DIR}/_core.pyi DESTINATION closerange)
    endif()
  endif()
endif()

if(CLOSERANGE_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
