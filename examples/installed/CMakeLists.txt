# examples/02_control_loop.cpp built against an installed mpic, in a tree of its own:
#   cmake --install build/cpp --prefix /opt/mpic
#   cmake -S examples/installed -B build/consumer -DCMAKE_PREFIX_PATH=/opt/mpic && cmake --build build/consumer
cmake_minimum_required(VERSION 3.18)
project(mpic_consumer LANGUAGES CXX)
find_package(mpic 0.1 REQUIRED)
add_executable(02_control_loop ../02_control_loop.cpp)
target_link_libraries(02_control_loop PRIVATE mpic::mpic)
