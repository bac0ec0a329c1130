# SPDX-License-Identifier: MIT
# gmf_bench: the classical pipeline of spec §6 on the real 3DMatch redkitchen 0-6 pair.
# bench/run_side_by_side.sh runs it next to scripts/o3d_fpfh_baseline.py (docs/benchmarks.md).
find_package(benchmark REQUIRED)
add_executable(gmf_bench ${CMAKE_CURRENT_SOURCE_DIR}/gmf_bench.cpp)
target_link_libraries(gmf_bench PRIVATE gmf_core benchmark::benchmark)
target_compile_definitions(gmf_bench PRIVATE GMF_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
if(GMF_TCMALLOC)
  target_link_libraries(gmf_bench PRIVATE ${GMF_TCMALLOC})
endif()
gmf_warnings(gmf_bench)
