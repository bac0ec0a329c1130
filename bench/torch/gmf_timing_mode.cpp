// SPDX-License-Identifier: MIT
// --gmf-timing[=SIZES]: GMF's cost like the paper's Table 1 (issue 4 item 8). Each GMF
// component on its own and the whole GMF-PointDSC forward against the plain one, on the same
// points (experiments/gmf_timing.hpp; `gmf experiment timing` does the same on a pair of the user's
// data). Random views: the cost does not depend on the pixels.
#include <cstdint>
#include <cstdio>
#include <vector>

#include "bench_common.hpp"
#include "gmf/experiments/gmf_timing.hpp"
#include "modes.hpp"

namespace gmf::bench {

using namespace gmf::models;

int run_gmf_timing(const std::vector<int64_t>& sizes, int repetitions) {
    const torch::Tensor src_image = torch::rand({1, 3, 120, 160});
    const torch::Tensor tgt_image = torch::rand({1, 3, 120, 160});
    gmf::experiments::GMFTimingOptions o;
    o.sizes = sizes;
    o.repetitions = repetitions;
    o.threads = 0;  // main() set them
    const auto r = gmf::experiments::time_gmf_components(
        [&](int64_t n) {
            BackboneInput in = bench_input(bench_set(n));
            in.src_image = src_image;
            in.tgt_image = tgt_image;
            return in;
        },
        o);
    std::printf("%s", gmf::experiments::gmf_timing_markdown(r).c_str());
    return 0;
}

}  // namespace gmf::bench
