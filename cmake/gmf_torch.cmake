# SPDX-License-Identifier: MIT
# gmf_torch: the LibTorch part of gmf (docs/design.md): src/gmf/models/**, src/gmf/training/** and
# any src/gmf/**/*_torch.cpp. A torch translation unit costs ~17 s and 1.1 GB to compile, so keep
# them few; one precompiled <torch/torch.h> is built here and reused by the other torch targets.
find_package(Torch REQUIRED)

file(GLOB_RECURSE GMF_TORCH_SOURCES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/src/gmf/models/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/training/*.cpp
     ${PROJECT_SOURCE_DIR}/src/gmf/*_torch.cpp)
list(REMOVE_DUPLICATES GMF_TORCH_SOURCES)
# models/backbone_config.cpp is torch-free and in gmf_core (CMakeLists.txt).
list(FILTER GMF_TORCH_SOURCES EXCLUDE REGEX "/models/backbone_config\\.cpp$")

add_library(gmf_torch STATIC ${GMF_TORCH_SOURCES})
add_library(gmf::torch ALIAS gmf_torch)
set_target_properties(gmf_torch PROPERTIES EXPORT_NAME torch POSITION_INDEPENDENT_CODE ON)
target_link_libraries(gmf_torch PUBLIC gmf_core ${TORCH_LIBRARIES})
# PRIVATE + REUSE_FROM builds one .gch (a PUBLIC PCH is rebuilt for every consumer).
target_precompile_headers(gmf_torch PRIVATE <torch/torch.h>)
# The torch headers, not our code, dominate each TU's cost, so each folder's sources compile as
# one unity translation unit: one concept per file stays, the compiler runs a few times (from
# scratch on 2 cores: 127 s for gmf_torch, against 369 s with one TU per file). A file-local helper
# needs a name unique among its folder's files only, and a file added elsewhere never regroups it.
function(gmf_unity_by_folder target)
  if(NOT GMF_UNITY_BUILD)
    return()
  endif()
  get_target_property(sources ${target} SOURCES)
  foreach(src IN LISTS sources)
    get_filename_component(dir "${src}" DIRECTORY)
    file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}" "${dir}")
    string(MAKE_C_IDENTIFIER "${rel}" group)
    set_source_files_properties("${src}" PROPERTIES UNITY_GROUP "${group}")
  endforeach()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
endfunction()
gmf_unity_by_folder(gmf_torch)
gmf_warnings(gmf_torch)

# Links an executable against gmf_torch and tcmalloc (glibc's fresh mmap per big tensor costs
# ~150 ms per 100 MB on the target VMs; docs/toolchain.md §1) and reuses the torch PCH.
function(gmf_link_torch target)
  target_link_libraries(${target} PRIVATE gmf_torch)
  if(GMF_TCMALLOC)
    target_link_libraries(${target} PRIVATE ${GMF_TCMALLOC})
  endif()
  target_precompile_headers(${target} REUSE_FROM gmf_torch)
  # The PCH was made for position-independent gmf_torch: GCC ignores it under another -fpie/-fpic
  # setting (-Winvalid-pch) and every unity batch then parses <torch/torch.h> again.
  target_compile_options(${target} PRIVATE -fPIC)
endfunction()

# The gmf command's learned-model subcommands live in apps/gmf/*_torch.cpp; when there are any, the
# command links gmf_torch and main.cpp registers them through add_torch_commands() (commands.hpp).
# No PCH here: gmf's other translation units do not include torch.
file(GLOB GMF_APP_TORCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/gmf/*_torch.cpp)
if(GMF_APP_TORCH_SOURCES)
  target_sources(gmf PRIVATE ${GMF_APP_TORCH_SOURCES})
  target_link_libraries(gmf PRIVATE gmf_torch)
  target_compile_definitions(gmf PRIVATE GMF_WITH_TORCH_COMMANDS=1)
endif()

# gmf_torch_bench: every learned backbone's inference time and peak RSS per N, and a training
# step per backbone (bench/torch/: main.cpp picks the mode, one file per mode, bench_common.cpp
# what they share; docs/benchmarks-models.md has the tables).
if(GMF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(gmf_torch_bench
    ${PROJECT_SOURCE_DIR}/bench/torch/main.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/bench_common.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/infer_train_benchmarks.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/table_mode.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/compare_mode.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/breakdown_mode.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/gmf_timing_mode.cpp
    ${PROJECT_SOURCE_DIR}/bench/torch/fusion_parts_mode.cpp)
  target_link_libraries(gmf_torch_bench PRIVATE benchmark::benchmark nlohmann_json::nlohmann_json)
  gmf_link_torch(gmf_torch_bench)
  target_compile_definitions(gmf_torch_bench PRIVATE GMF_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gmf_warnings(gmf_torch_bench)
endif()
