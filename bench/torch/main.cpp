// SPDX-License-Identifier: MIT
// Backbone benchmark (issue 3 item 8): test-time inference (network + the backbone's own solver)
// of every backbone at N = 1000 … 50 000 with the peak RSS of its process, and one training step
// (forward + loss + backward + optimiser step) at N = 1000, batch 16, on 2 threads.
// bench_common.hpp lists the configurations, the inputs and the weights.
//
//   gmf_torch_bench --table [--models=pointdsc-tiled,pointdsc-dense,pointcn,3dregnet,dgr]
//                   [--sizes=1000,5000,20000,50000] [--dense-sizes=1000,5000]
//                   [--dgr-sizes=1000,5000,20000,50000] [--repetitions=3] [--threads=2]
//                   [--train=pointdsc,pointdsc-bce,pointcn,3dregnet,dgr | --no-train] [--json]
//                   [--train-shapes=16x1000,4x500]   (batch × N of the training steps)
//       runs every configuration in its own process (peak RSS is per process: VmHWM) and
//       prints a markdown table (or one JSON line per row). N >= 20 000 runs once per process.
//       The children run with OMP_WAIT_POLICY=passive unless it is set (see run_table).
//   gmf_torch_bench --compare=CASE.pt
//       runs both PointDSC forms on a case written by scripts/pointdsc_reference_bench.py --save
//       and prints their differences to its outputs.
//   gmf_torch_bench --breakdown=N       PointDSC's tiled form, stage by stage.
//   gmf_torch_bench --gmf-timing[=1000,5000] [--repetitions=5]
//       GMF's cost like the paper's Table 1 (issue 4 item 8): the image encoder, Fusion-1, one
//       LCPE, one Fusion-2, PointDSC's feature network and the full forward with and without GMF,
//       two 160×120 images, wall ms (medians).
//   gmf_torch_bench --fusion-parts[=1000,5000] [--repetitions=15]
//       one Fusion-2 layer, whole and part by part (LCPE, attention, the feed-forward's GEMMs and
//       GEGLU), and the feed-forward's GEMMs in bfloat16 with their error, wall ms (medians).
//   gmf_torch_bench [--benchmark_* flags]   plain Google Benchmark (infer/<model>/n:<N>,
//                                           train/<model>/batch:<B>/n:<N>, B × N = 16 × 1000
//                                           or 4 × 500).
#include <torch/torch.h>

#include <string>

#include "bench_common.hpp"
#include "modes.hpp"

int main(int argc, char** argv) {
    using namespace gmf::bench;
    const int threads = std::stoi(flag_value(argc, argv, "threads", "2"));
    // --table only spawns children, which set their own thread count from --threads.
    if (has_flag(argc, argv, "table")) return run_table(argc, argv);
    at::set_num_threads(threads);
    if (has_flag(argc, argv, "compare")) return run_compare(flag_value(argc, argv, "compare", ""));
    if (has_flag(argc, argv, "gmf-timing")) {
        std::string sizes = flag_value(argc, argv, "gmf-timing", "1000,5000");
        if (sizes.empty()) sizes = "1000,5000";
        return run_gmf_timing(parse_sizes(sizes),
                              std::stoi(flag_value(argc, argv, "repetitions", "5")));
    }
    if (has_flag(argc, argv, "fusion-parts")) {
        std::string sizes = flag_value(argc, argv, "fusion-parts", "1000,5000");
        if (sizes.empty()) sizes = "1000,5000";
        return run_fusion_parts(parse_sizes(sizes),
                                std::stoi(flag_value(argc, argv, "repetitions", "15")));
    }
    if (has_flag(argc, argv, "breakdown")) {
        return run_breakdown(std::stoll(flag_value(argc, argv, "breakdown", "5000")),
                             std::stoi(flag_value(argc, argv, "repetitions", "1")));
    }
    return run_benchmarks(argc, argv);
}
