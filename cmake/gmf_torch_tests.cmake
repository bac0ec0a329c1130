# SPDX-License-Identifier: MIT
# gmf_torch_tests: every torch-linked test in one binary (a torch executable takes ~0.8 s and
# 160 MB just to start): tests/models/**, tests/training/** and tests/**/*_torch_test.cpp.
# Parity suites are named parity_<model> so that `ctest -R parity` selects them.
file(GLOB_RECURSE GMF_TORCH_TEST_SOURCES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/tests/models/*_test.cpp
     ${PROJECT_SOURCE_DIR}/tests/training/*_test.cpp
     ${PROJECT_SOURCE_DIR}/tests/*_torch_test.cpp)
list(REMOVE_DUPLICATES GMF_TORCH_TEST_SOURCES)
# A local build may leave out sources another change has broken, e.g. -DGMF_TORCH_TESTS_EXCLUDE=
# "tests/training/" (a regex on the path); empty (the default) builds them all.
set(GMF_TORCH_TESTS_EXCLUDE "" CACHE STRING "Regex of torch test sources to leave out")
if(GMF_TORCH_TESTS_EXCLUDE)
  list(FILTER GMF_TORCH_TEST_SOURCES EXCLUDE REGEX "${GMF_TORCH_TESTS_EXCLUDE}")
endif()

add_executable(gmf_torch_tests ${GMF_TORCH_TEST_SOURCES} ${PROJECT_SOURCE_DIR}/tests/test_data.cpp)
target_include_directories(gmf_torch_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(gmf_torch_tests PRIVATE GTest::gtest_main GTest::gmock)
gmf_link_torch(gmf_torch_tests)
# One unity TU per folder, as gmf_torch (cmake/gmf_torch.cmake): a file-local helper's name is
# unique among its folder's test files.
gmf_unity_by_folder(gmf_torch_tests)
target_compile_definitions(gmf_torch_tests PRIVATE
  GMF_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  GMF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GMF_BINARY="$<TARGET_FILE:gmf>")
gmf_warnings(gmf_torch_tests)
gtest_discover_tests(gmf_torch_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
