# libFuzzer harnesses for the C++ decoders and loaders (`make fuzz`; CLOSERANGE_BUILD_FUZZ=ON in
# their own build dir, clang only). Only the stages they reach are compiled, with ASan + UBSan and
# libFuzzer's coverage: sensor (conversions), core, robot (URDF, meshes through assimp).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CLOSERANGE_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CLOSERANGE_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)
file(GLOB CLOSERANGE_FUZZ_CORE_SOURCES
  ${PROJECT_SOURCE_DIR}/cpp/src/core/*.cpp ${PROJECT_SOURCE_DIR}/cpp/src/sensor/*.cpp
  ${PROJECT_SOURCE_DIR}/cpp/src/robot/*.cpp)
add_library(closerange_fuzz_core STATIC ${CLOSERANGE_FUZZ_CORE_SOURCES})
target_include_directories(closerange_fuzz_core
  PUBLIC ${PROJECT_SOURCE_DIR}/cpp/include ${PROJECT_SOURCE_DIR}/cpp/src)
target_include_directories(closerange_fuzz_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
target_link_libraries(closerange_fuzz_core
  PUBLIC Eigen3::Eigen octomap-static octomath-static urdfdom::urdfdom_model assimp::assimp Threads::Threads)
target_compile_options(closerange_fuzz_core PRIVATE ${CLOSERANGE_FUZZ_FLAGS})

foreach(harness conversions mesh urdf)
  add_executable(fuzz_${harness} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${harness}.cpp)
  target_link_libraries(fuzz_${harness} PRIVATE closerange_fuzz_core)
  target_compile_options(fuzz_${harness} PRIVATE ${CLOSERANGE_FUZZ_FLAGS})
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_${harness} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endforeach()
