// SPDX-License-Identifier: MIT
// The paper's Table 1 on this machine (issue 4 item 8): the time of each GMF component on its own
// and of the whole GMF-PointDSC forward against the plain PointDSC, on the same correspondences and
// views. `gmf experiment timing` (on a pair of the user's data) and `gmf_torch_bench --gmf-timing`
// both call it. Weights are the seeded initialisation: the cost does not depend on their values.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "gmf/models/backbone.hpp"

namespace gmf::experiments {

struct GMFTimingOptions {
    std::vector<int64_t> sizes = {1000, 5000};  // correspondence counts N
    int repetitions = 5;                        // timed runs per component (median), after a warm-up
    int threads = 2;                            // LibTorch intra-op threads (0 = leave as is)
    void validate() const;                      // throws InvalidArgument naming the field
};

struct GMFTimingRow {
    std::string component;  // e.g. "one Fusion-2 (LCPE included)"
    int64_t n = 0;
    double ms = 0.0;        // median wall time
    double share = 0.0;     // ms / the GMF forward's ms at this N
};

struct GMFTimingResult {
    std::vector<GMFTimingRow> rows;        // per N, the components in the paper's order
    std::vector<double> overhead_percent;  // per N: (GMF forward − plain) / plain · 100
    double plain_ms(int64_t n) const;      // full forward + solver of the plain PointDSC
    double gmf_ms(int64_t n) const;        // the same with GMF
};

// `input(n)` gives a correspondence set of size n ([1, n, ·] tensors of BackboneInput) with its two
// views in src_image / tgt_image ([1, 3, H, W] in [0, 1]); it is called once per size.
GMFTimingResult time_gmf_components(const std::function<models::BackboneInput(int64_t)>& input,
                                    const GMFTimingOptions& options = {});

// The table as Markdown: | component | N | wall ms | share of the GMF forward |, then the
// overhead per N.
std::string gmf_timing_markdown(const GMFTimingResult& r);

}  // namespace gmf::experiments
