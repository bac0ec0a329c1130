// SPDX-License-Identifier: MIT
// One entry point per gmf_torch_bench mode, each in its own file; main.cpp picks one by flag.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gmf::bench {

// infer_train_benchmarks.cpp: plain Google Benchmark over argv (less --threads).
int run_benchmarks(int argc, char** argv);
// table_mode.cpp: --table, one child process of this executable per row.
int run_table(int argc, char** argv);
// compare_mode.cpp: --compare=CASE.pt.
int run_compare(const std::string& path);
// breakdown_mode.cpp: --breakdown=N.
int run_breakdown(int64_t n, int repetitions);
// gmf_timing_mode.cpp: --gmf-timing[=SIZES].
int run_gmf_timing(const std::vector<int64_t>& sizes, int repetitions);
// fusion_parts_mode.cpp: --fusion-parts[=SIZES].
int run_fusion_parts(const std::vector<int64_t>& sizes, int repetitions);

}  // namespace gmf::bench
