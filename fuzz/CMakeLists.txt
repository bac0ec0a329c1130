# SPDX-License-Identifier: MIT
# libFuzzer targets, one per parser (docs/fuzzing.md; run them with scripts/fuzz). Needs clang:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DGMF_BUILD_FUZZ=ON -DGMF_BUILD_TESTS=OFF \
#     -DGMF_BUILD_BENCH=OFF -DGMF_WITH_TORCH=OFF
# The parsers are what is under test, so they are compiled here a second time with the sanitizers
# (gmf_fuzz_io) instead of linking the uninstrumented gmf_core.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GMF_BUILD_FUZZ needs clang (libFuzzer); configure with CC=clang CXX=clang++")
endif()

set(GMF_FUZZ_SANITIZERS address,undefined)
set(GMF_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fno-sanitize-recover=all)

set(GMF_FUZZ_IO_SOURCES
    ${PROJECT_SOURCE_DIR}/src/gmf/core/correspondences.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/core/point_cloud.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/core/transform.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/data/datasets/prepared_manifest.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/geometry/fpfh_json.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/geometry/fpfh_options.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/atomic_file.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/correspondence_file.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/detail/cloud_check.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/detail/text.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/image.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/kitti.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/mapped_file.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/npy.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/npz.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/pcd.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/ply.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/rgbd.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/io/threedmatch.cpp)
add_library(gmf_fuzz_io STATIC ${GMF_FUZZ_IO_SOURCES})
target_include_directories(gmf_fuzz_io PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_options(gmf_fuzz_io PUBLIC ${GMF_FUZZ_FLAGS}
                       PRIVATE -fsanitize=fuzzer-no-link,${GMF_FUZZ_SANITIZERS})
target_link_options(gmf_fuzz_io PUBLIC -fsanitize=${GMF_FUZZ_SANITIZERS})
# libpng / libjpeg stay uninstrumented system libraries: what is fuzzed is gmf's use of them.
target_link_libraries(gmf_fuzz_io PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE PNG::PNG JPEG::JPEG ZLIB::ZLIB)
gmf_warnings(gmf_fuzz_io)

# fuzz_<name>.cpp -> fuzz_<name>
set(GMF_FUZZ_TARGETS ply pcd kitti_bin threedmatch text image npz corr json)
foreach(name IN LISTS GMF_FUZZ_TARGETS)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,${GMF_FUZZ_SANITIZERS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,${GMF_FUZZ_SANITIZERS})
  target_link_libraries(fuzz_${name} PRIVATE gmf_fuzz_io)
  gmf_warnings(fuzz_${name})
endforeach()

# Writes the generated seed corpus (binary files made by gmf's own writers); scripts/fuzz runs it.
add_executable(fuzz_make_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
target_compile_options(fuzz_make_seeds PRIVATE -fsanitize=${GMF_FUZZ_SANITIZERS})
target_link_libraries(fuzz_make_seeds PRIVATE gmf_fuzz_io)
# tests/io/jpeg_test_util.hpp: libjpeg-made JPEG seeds, as the image tests make them.
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
gmf_warnings(fuzz_make_seeds)

add_custom_target(gmf_fuzz DEPENDS fuzz_make_seeds)
foreach(name IN LISTS GMF_FUZZ_TARGETS)
  add_dependencies(gmf_fuzz fuzz_${name})
endforeach()

# The weights reader links LibTorch (Debian's, uninstrumented): what is fuzzed is gmf's reader
# around it (models/state_dict.cpp, compiled here with the sanitizers) and the bytes LibTorch
# hands it. Built when LibTorch is found (scripts/fuzz configures with it when installed).
find_package(Torch QUIET)
if(Torch_FOUND)
  add_executable(fuzz_checkpoint
    ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_checkpoint.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/models/state_dict.cpp
    ${PROJECT_SOURCE_DIR}/src/gmf/models/detail/checkpoint_outline.cpp)
  target_include_directories(fuzz_checkpoint PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(fuzz_checkpoint PRIVATE ${GMF_FUZZ_FLAGS} -fsanitize=fuzzer,${GMF_FUZZ_SANITIZERS})
  target_link_options(fuzz_checkpoint PRIVATE -fsanitize=fuzzer,${GMF_FUZZ_SANITIZERS})
  target_link_libraries(fuzz_checkpoint PRIVATE gmf_fuzz_io ${TORCH_LIBRARIES})
  add_executable(fuzz_make_checkpoint_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_checkpoint_seeds.cpp)
  target_link_libraries(fuzz_make_checkpoint_seeds PRIVATE ${TORCH_LIBRARIES})
  add_dependencies(gmf_fuzz fuzz_checkpoint fuzz_make_checkpoint_seeds)
else()
  message(STATUS "fuzz: LibTorch not found, fuzz_checkpoint not built")
endif()
