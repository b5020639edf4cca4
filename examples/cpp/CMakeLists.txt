# A program of a C++ consumer: builds against an installed closerange.
#   cmake --install BUILD --prefix PREFIX
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
cmake_minimum_required(VERSION 3.22)
project(closerange_example LANGUAGES CXX)

find_package(closerange 0.1 REQUIRED)

add_executable(one_frame one_frame.cpp)
target_link_libraries(one_frame PRIVATE closerange::core)
target_compile_features(one_frame PRIVATE cxx_std_20)
# The built-in robot as installed, the default when no URDF is given.
target_compile_definitions(one_frame PRIVATE CLOSERANGE_INSTALLED_DATA="${closerange_DATA_DIR}")
