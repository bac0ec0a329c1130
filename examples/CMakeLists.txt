# SPDX-License-Identifier: MIT
# Programs built against an installed gmf, as a user's project would be:
#   cmake --install build --prefix PREFIX
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-examples
cmake_minimum_required(VERSION 3.25)
project(gmf_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(gmf 0.1 REQUIRED)

add_executable(register_pair register_pair.cpp)
target_link_libraries(register_pair PRIVATE gmf::core)

if(TARGET gmf::torch)  # a gmf built with LibTorch: the learned methods
  add_executable(register_with_images register_with_images.cpp)
  target_link_libraries(register_with_images PRIVATE gmf::torch)
endif()
