# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.25)
project(gmf VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(GMF_BUILD_TESTS "Build the test suite" ON)
option(GMF_BUILD_BENCH "Build the benchmarks" ON)
option(GMF_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(GMF_WITH_TORCH "Build the learned models (LibTorch)" ON)
option(GMF_BUILD_PYTHON "Build the Python package (pybind11), when pybind11 and Python 3 are found" ON)
option(GMF_UNITY_BUILD "Compile the torch sources and torch tests as one unity TU per folder" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(Open3D REQUIRED)          # no version argument: its ConfigVersion wants an exact match
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(ZLIB REQUIRED)           # .npz archives (io/npz.cpp): deflate and CRC-32
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)  # SHA-256 of checkpoints (io/sha256.cpp)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# tcmalloc: glibc serves big blocks with fresh mmap, which costs ~150 ms per 100 MB on the target VMs.
find_library(GMF_TCMALLOC NAMES tcmalloc_minimal libtcmalloc_minimal.so.4
             PATHS /usr/lib/x86_64-linux-gnu)

include(GNUInstallDirs)
include(cmake/warnings.cmake)

# gmf_core: everything that does not need LibTorch (docs/design.md): fast to build, used by the
# fuzzers and the classical pipeline.
file(GLOB_RECURSE GMF_CORE_SOURCES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/src/gmf/core/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/io/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/geometry/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/correspondence/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/data/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/estimators/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/evaluation/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/pipeline/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/experiments/*.cpp
     # torch-free: the learned settings the classical command line and experiments also name
     ${PROJECT_SOURCE_DIR}/src/gmf/models/backbone_config.cpp)
list(FILTER GMF_CORE_SOURCES EXCLUDE REGEX "_torch\\.cpp$")
# The reports' scripts live as .js files and are compiled in as strings (evaluation/point_viewer.hpp);
# editing one re-runs this configure step.
foreach(js point_viewer report_check)
  set(js_file ${PROJECT_SOURCE_DIR}/src/gmf/evaluation/${js}.js)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${js_file})
  file(READ ${js_file} GMF_JS_${js})
  if(GMF_JS_${js} MATCHES "\\)gmfjs\"")
    message(FATAL_ERROR "${js_file} holds the raw-string delimiter )gmfjs\"")
  endif()
endforeach()
configure_file(cmake/report_scripts.cpp.in ${PROJECT_BINARY_DIR}/generated/report_scripts.cpp @ONLY)
list(APPEND GMF_CORE_SOURCES ${PROJECT_BINARY_DIR}/generated/report_scripts.cpp)
add_library(gmf_core STATIC ${GMF_CORE_SOURCES})
add_library(gmf::core ALIAS gmf_core)
# PIC: the installed archive also links into users' shared libraries and the Python module.
set_target_properties(gmf_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)
if(GMF_WITH_TORCH)
  set(GMF_WITH_TORCH_01 1)
else()
  set(GMF_WITH_TORCH_01 0)
endif()
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/generated/gmf/version.hpp @ONLY)
target_include_directories(gmf_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(gmf_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads OpenMP::OpenMP_CXX
  PRIVATE Open3D::Open3D nanoflann::nanoflann PNG::PNG JPEG::JPEG ZLIB::ZLIB OpenSSL::Crypto)
gmf_warnings(gmf_core)
# The descriptor scan's squared distances equal the k-d tree's bit for bit
# (src/gmf/geometry/descriptor_scan.hpp) only if neither fuses a multiply-add, whatever -march is.
set_source_files_properties(src/gmf/geometry/descriptor_scan.cpp src/gmf/geometry/kdtree.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The models in the source tree are the last place a build-tree gmf looks for its shipped models
# (pipeline/shipped_models.hpp).
set_source_files_properties(src/gmf/pipeline/shipped_models.cpp PROPERTIES
                            COMPILE_DEFINITIONS GMF_SOURCE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

add_executable(gmf ${PROJECT_SOURCE_DIR}/apps/gmf/main.cpp)
file(GLOB GMF_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/gmf/*.cpp)
list(FILTER GMF_APP_SOURCES EXCLUDE REGEX "(_torch|/main)\\.cpp$")  # *_torch: cmake/gmf_torch.cmake
target_sources(gmf PRIVATE ${GMF_APP_SOURCES})
target_link_libraries(gmf PRIVATE gmf_core CLI11::CLI11)
install(TARGETS gmf RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# models/campaign/ holds unfinished training runs (scripts/campaign), not models to ship.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/gmf/models
        FILES_MATCHING PATTERN "*.pt" PATTERN "README.md" PATTERN "campaign" EXCLUDE)
if(GMF_TCMALLOC)
  target_link_libraries(gmf PRIVATE ${GMF_TCMALLOC})
endif()
gmf_warnings(gmf)

# gmf_torch: models/, training/ and *_torch.cpp files (docs/design.md); see cmake/gmf_torch.cmake.
if(GMF_WITH_TORCH)
  include(cmake/gmf_torch.cmake)
endif()

include(cmake/gmf_install.cmake)


if(GMF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GMF_BUILD_PYTHON)
  # Debian's interpreter by default: pybind11, numpy and pytest come as its packages
  # (scripts/install-deps); a pyenv or conda python3 earlier in PATH lacks them.
  # -DPython3_EXECUTABLE=... builds for another one.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH
        "the Python interpreter the gmf package is built for")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.10 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "gmf: no pybind11 / Python 3 development files: the Python package is not built")
  endif()
endif()
if(GMF_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(GMF_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
