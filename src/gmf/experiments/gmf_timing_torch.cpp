// SPDX-License-Identifier: MIT
#include "gmf/experiments/gmf_timing.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/inference.hpp"

namespace gmf::experiments {

namespace {

double gmf_timing_median_ms(const std::function<void()>& f, int repetitions) {
    f();  // warm-up: first-touch allocations and OpenMP start are not the component's cost
    std::vector<double> t;
    for (int r = 0; r < repetitions; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                        .count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

double gmf_timing_row_ms(const GMFTimingResult& r, int64_t n, const std::string& prefix) {
    for (const auto& row : r.rows) {
        if (row.n == n && row.component.rfind(prefix, 0) == 0) return row.ms;
    }
    throw InvalidArgument("GMFTimingResult: no row '" + prefix + "' at N = " + std::to_string(n));
}

const char* const kGMFTimingPlain = "full forward + solver, plain PointDSC";
const char* const kGMFTimingGMF = "full forward + solver, GMF-PointDSC";

}  // namespace

void GMFTimingOptions::validate() const {
    if (sizes.empty()) throw InvalidArgument("GMFTimingOptions.sizes: empty");
    for (int64_t n : sizes) {
        if (n < 3) {
            throw InvalidArgument("GMFTimingOptions.sizes: " + std::to_string(n) +
                                  " (a rigid transform needs at least 3 correspondences)");
        }
    }
    if (repetitions < 1) {
        throw InvalidArgument("GMFTimingOptions.repetitions = " + std::to_string(repetitions) +
                              ": must be >= 1");
    }
    if (threads < 0) {
        throw InvalidArgument("GMFTimingOptions.threads = " + std::to_string(threads) +
                              ": must be >= 0");
    }
}

double GMFTimingResult::plain_ms(int64_t n) const { return gmf_timing_row_ms(*this, n, kGMFTimingPlain); }
double GMFTimingResult::gmf_ms(int64_t n) const { return gmf_timing_row_ms(*this, n, kGMFTimingGMF); }

GMFTimingResult time_gmf_components(const std::function<models::BackboneInput(int64_t)>& input,
                                    const GMFTimingOptions& options) {
    using namespace models;
    options.validate();
    const models::ScopedTorchThreads threads(options.threads);
    torch::NoGradGuard no_grad;
    // The tiled form: the one inference uses (the dense form is the parity reference).
    torch::manual_seed(0);
    PointDSC plain(PointDSCOptions().evaluation(PointDSCEvaluation::kTiled));
    torch::manual_seed(0);
    PointDSC gmf(PointDSCOptions().evaluation(PointDSCEvaluation::kTiled).gmf(GMFOptions().enabled(true)));
    plain->eval();
    gmf->eval();
    GMFTimingResult result;
    const int reps = options.repetitions;
    for (const int64_t n : options.sizes) {
        const BackboneInput in = input(n);
        if (in.num_corr() != n || !in.src_image.defined() || !in.tgt_image.defined()) {
            throw InvalidArgument("time_gmf_components: input(" + std::to_string(n) +
                                  ") must give " + std::to_string(n) +
                                  " correspondences and both views");
        }
        NonLocalNetImpl& enc = *gmf->encoder;
        const torch::Tensor tokens = enc.image_encoder->tokens(in.src_image);
        const torch::Tensor f_i = enc.image_context(in.src_image, in.tgt_image);
        const torch::Tensor f_p = torch::randn({1, n, plain->options.num_channels()});
        FusionLayerImpl& fusion2 = *enc.nonlocal[0]->fusion_layer_2;
        const CompatibilityGraph graph = gmf->compatibility_graph(in);
        const torch::Tensor corr = in.corr.permute({0, 2, 1});
        std::vector<std::pair<std::string, double>> rows;
        const auto time = [&](const std::string& name, const std::function<void()>& f) {
            rows.emplace_back(name, gmf_timing_median_ms(f, reps));
        };
        time("image encoder (ResNet34 to layer2, one image)",
             [&] { enc.image_encoder->tokens(in.src_image); });
        time("Fusion-1 (" + std::to_string(tokens.size(1)) + " × " + std::to_string(tokens.size(1)) +
                 " tokens)",
             [&] { enc.fusion_layer_1->forward(tokens, tokens); });
        time("one LCPE (queries + context)", [&] {
            fusion2.cpe->encode_query(f_p);
            fusion2.cpe->encode_context(f_i);
        });
        time("one Fusion-2 (LCPE included)", [&] { fusion2.forward(f_p, f_i); });
        time("feature network, plain (" + std::to_string(plain->options.num_layers()) +
                 " × PointCN + NonLocal)",
             [&] { plain->encoder->forward(corr, graph); });
        time("feature network, GMF (+ " + std::to_string(plain->options.num_layers()) +
                 " Fusion-2)",
             [&] { enc.forward(corr, graph, f_i); });
        time(kGMFTimingPlain, [&] { plain->infer(in); });
        time(kGMFTimingGMF, [&] { gmf->infer(in); });
        const double t_gmf = rows.back().second, t_plain = rows[rows.size() - 2].second;
        for (const auto& [name, ms] : rows) result.rows.push_back({name, n, ms, ms / t_gmf});
        result.overhead_percent.push_back(100.0 * (t_gmf - t_plain) / t_plain);
    }
    return result;
}

std::string gmf_timing_markdown(const GMFTimingResult& r) {
    std::string md = "| component | N | wall ms | share of the GMF forward |\n|---|---:|---:|---:|\n";
    char buf[256];
    for (const auto& row : r.rows) {
        std::snprintf(buf, sizeof buf, "| %s | %ld | %.1f | %.1f%% |\n", row.component.c_str(),
                      static_cast<long>(row.n), row.ms, 100.0 * row.share);
        md += buf;
    }
    std::vector<int64_t> sizes;
    for (const auto& row : r.rows) {
        if (std::find(sizes.begin(), sizes.end(), row.n) == sizes.end()) sizes.push_back(row.n);
    }
    for (std::size_t k = 0; k < sizes.size() && k < r.overhead_percent.size(); ++k) {
        std::snprintf(buf, sizeof buf, "| **GMF overhead** | %ld | %.1f | **%+.1f%% of plain** |\n",
                      static_cast<long>(sizes[k]), r.gmf_ms(sizes[k]) - r.plain_ms(sizes[k]),
                      r.overhead_percent[k]);
        md += buf;
    }
    return md;
}

}  // namespace gmf::experiments
