# SPDX-License-Identifier: MIT
find_package(GTest REQUIRED)
include(GoogleTest)

# gmf_tests: every torch-free test, mirroring src/gmf (tests/<area>/<file>_test.cpp).
file(GLOB_RECURSE GMF_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER GMF_TEST_SOURCES EXCLUDE REGEX "(_torch_test\\.cpp|/models/.*|/training/.*)$")
add_executable(gmf_tests ${GMF_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/test_data.cpp)
target_include_directories(gmf_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The image tests encode with libpng/libjpeg directly to check our decoders.
target_link_libraries(gmf_tests PRIVATE gmf_core GTest::gtest_main GTest::gmock PNG::PNG JPEG::JPEG)
target_compile_definitions(gmf_tests PRIVATE
  GMF_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  GMF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GMF_BINARY="$<TARGET_FILE:gmf>")
add_dependencies(gmf_tests gmf)
gtest_discover_tests(gmf_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# gmf_torch_tests: every torch-linked test in one binary (a torch executable takes ~0.8 s and
# 160 MB just to start). Defined in cmake/gmf_torch.cmake's tests part.
if(GMF_WITH_TORCH)
  include(${PROJECT_SOURCE_DIR}/cmake/gmf_torch_tests.cmake)
endif()

# The installed package (issue 18 item 1): cmake --install into a temporary prefix, examples/
# built against it with find_package(gmf), run on the real and a synthetic pair, and compared
# with the installed gmf command's transforms.
add_test(NAME Install.PackageBuildsAndRunsTheExamples
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh
                 ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Install.PackageBuildsAndRunsTheExamples PROPERTIES TIMEOUT 900)

# Every umbrella header (src/gmf/<area>.hpp) lists its area's public headers; umbrella_test.cpp
# and models/umbrella_torch_test.cpp compile them together.
add_test(NAME Umbrellas.ListEveryPublicHeader
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/src
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/umbrella_check.cmake)
