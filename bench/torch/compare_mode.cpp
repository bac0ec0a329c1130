// SPDX-License-Identifier: MIT
// --compare=CASE.pt: both PointDSC forms against the reference script's outputs on its own input
// (scripts/pointdsc_reference_bench.py --save): the side-by-side times compare the same function
// only where the outputs agree.
#include <cstdio>
#include <string>

#include "bench_common.hpp"
#include "modes.hpp"

namespace gmf::bench {

using namespace gmf::models;

int run_compare(const std::string& path) {
    const TensorDict d = read_tensor_dict(path);
    const auto get = [&](const std::string& key) { return dict_get(d, key, path); };
    BenchSet s;
    s.src = get("src_keypts");
    s.tgt = get("tgt_keypts");
    s.corr = get("corr_pos");
    const BackboneInput in = bench_input(s);
    const torch::Tensor ref_features = get("corr_features");
    const torch::Tensor ref_logits = get("confidence_logits");
    const torch::Tensor ref_T = get("final_trans");
    const torch::Tensor ref_labels = get("final_labels");
    const torch::Tensor ref_seeds = std::get<0>(get("seeds").sort());
    torch::NoGradGuard no_grad;
    for (const bool tiled : {false, true}) {
        PointDSC model =
            pointdsc_model(tiled ? PointDSCEvaluation::kTiled : PointDSCEvaluation::kDense);
        model->eval();
        const PointDSCInference out = model->infer_detailed(in);
        const auto max_abs = [](const torch::Tensor& a, const torch::Tensor& b) {
            return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
        };
        const auto scale = [](const torch::Tensor& b) {
            return b.to(torch::kFloat64).abs().max().item<double>();
        };
        const SeedSolution& sol = out.sets[0];
        const torch::Tensor seeds = std::get<0>(sol.seeds.sort());
        const torch::Tensor labels = ref_labels.reshape({-1}).to(torch::kBool);
        std::printf(
            "%s vs reference (N = %ld): features max_abs %.3g (max|ref| %.3g, rel %.3g), logits "
            "max_abs %.3g (max|ref| %.3g, rel %.3g), final_trans max_abs %.3g, seeds same set: "
            "%s (%ld), labels identical: %s (%ld differ of %ld; %ld inliers)\n",
            tiled ? "tiled" : "dense", static_cast<long>(in.num_corr()),
            max_abs(out.features, ref_features), scale(ref_features),
            max_abs(out.features, ref_features) / scale(ref_features),
            max_abs(out.logits, ref_logits), scale(ref_logits),
            max_abs(out.logits, ref_logits) / scale(ref_logits),
            max_abs(sol.final_trans, ref_T.reshape({4, 4})),
            torch::equal(seeds, ref_seeds.reshape({-1})) ? "yes" : "NO",
            static_cast<long>(seeds.numel()),
            torch::equal(sol.initial_labels, labels) ? "yes" : "NO",
            static_cast<long>((sol.initial_labels != labels).sum().item<int64_t>()),
            static_cast<long>(labels.numel()), static_cast<long>(labels.sum().item<int64_t>()));
    }
    return 0;
}

}  // namespace gmf::bench
