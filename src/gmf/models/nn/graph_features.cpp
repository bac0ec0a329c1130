// SPDX-License-Identifier: MIT
#include "gmf/models/nn/graph_features.hpp"

#include <ATen/Parallel.h>

#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

// Below this a channel's spread is rounding, not signal: the channel is constant.
constexpr double kGraphConstantSpread = 1e-9;

torch::Tensor graph_standardise(const torch::Tensor& x) {  // [B, N] over N
    const torch::Tensor mean = x.mean(1, true);
    const torch::Tensor spread = x.std(1, /*unbiased=*/false, /*keepdim=*/true);
    return torch::where(spread > kGraphConstantSpread, (x - mean) / spread.clamp_min(1e-30),
                        torch::zeros_like(x));
}

void graph_standardise(std::vector<double>& x) {
    const double n = static_cast<double>(x.size());
    double mean = 0;
    for (double v : x) mean += v;
    mean /= n;
    double var = 0;
    for (double v : x) var += (v - mean) * (v - mean);
    const double spread = std::sqrt(var / n);
    for (double& v : x) v = spread > kGraphConstantSpread ? (v - mean) / spread : 0.0;
}

}  // namespace

void GraphFeatureOptions::validate() const {
    require(power_iterations > 0, "GraphFeatureOptions.power_iterations = ", power_iterations,
            ": must be positive");
    require(std::isfinite(gain) && gain > 0, "GraphFeatureOptions.gain = ", gain,
            ": must be finite and positive");
}

torch::Tensor graph_features(const torch::Tensor& beta, const GraphFeatureOptions& options) {
    options.validate();
    require(beta.dim() == 3 && beta.size(1) == beta.size(2) && beta.size(1) > 0,
            "graph_features: beta must be [B, N, N] with N > 0, got ", beta.sizes());
    require(beta.is_floating_point(), "graph_features: beta must be floating point, got ",
            beta.scalar_type());
    torch::NoGradGuard no_grad;
    const int64_t n = beta.size(1);
    const torch::Tensor b = beta.detach() * (1 - torch::eye(n, beta.options())).unsqueeze(0);
    const torch::Tensor degree = b.sum(-1);
    torch::Tensor u = torch::ones({beta.size(0), n, 1}, beta.options());
    for (int64_t it = 0; it < options.power_iterations; ++it) {
        u = b.bmm(u);
        u = u / u.norm(2, 1, true).clamp_min(1e-30);
    }
    const torch::Tensor eig = u.squeeze(-1) * std::sqrt(static_cast<double>(n));
    return torch::stack({graph_standardise(degree), graph_standardise(eig)}, -1) * options.gain;
}

torch::Tensor graph_features(const SparseCompatibility& beta, const GraphFeatureOptions& options) {
    options.validate();
    require(beta.defined(), "graph_features: the sparse compatibility is empty");
    const int64_t sets = beta.batch_size, n = beta.num_nodes;
    require(n > 0, "graph_features: N must be positive");
    const torch::Tensor row_ptr = beta.row_ptr.contiguous();
    const torch::Tensor col = beta.col.contiguous();
    const torch::Tensor val = beta.val.contiguous();
    const int64_t* rp = row_ptr.data_ptr<int64_t>();
    const int32_t* cp = col.data_ptr<int32_t>();
    const float* vp = val.data_ptr<float>();
    torch::Tensor out = torch::empty({sets, n, kGraphFeatureChannels}, torch::kFloat32);
    float* op = out.data_ptr<float>();
    // Hand-written: a CSR mat-vec per iteration, skipping the diagonal that the pattern stores
    // (β_ii = 1); torch's sparse tensors would need the pattern rebuilt without it.
    at::parallel_for(0, sets, 1, [&](int64_t begin, int64_t end) {
        std::vector<double> degree(static_cast<size_t>(n)), u(static_cast<size_t>(n)),
            next(static_cast<size_t>(n));
        for (int64_t b = begin; b < end; ++b) {
            const int64_t* rows = rp + b * (n + 1);
            const auto times_beta = [&](const std::vector<double>& x, std::vector<double>& y) {
                for (int64_t i = 0; i < n; ++i) {
                    double s = 0;
                    for (int64_t e = rows[i]; e < rows[i + 1]; ++e) {
                        if (cp[e] != i) s += static_cast<double>(vp[e]) * x[static_cast<size_t>(cp[e])];
                    }
                    y[static_cast<size_t>(i)] = s;
                }
            };
            std::fill(u.begin(), u.end(), 1.0);
            times_beta(u, degree);
            for (int64_t it = 0; it < options.power_iterations; ++it) {
                times_beta(u, next);
                double norm = 0;
                for (double v : next) norm += v * v;
                norm = std::max(std::sqrt(norm), 1e-30);
                for (int64_t i = 0; i < n; ++i) u[static_cast<size_t>(i)] = next[static_cast<size_t>(i)] / norm;
            }
            const double root_n = std::sqrt(static_cast<double>(n));
            for (double& v : u) v *= root_n;
            graph_standardise(degree);
            graph_standardise(u);
            for (int64_t i = 0; i < n; ++i) {
                degree[static_cast<size_t>(i)] *= options.gain;
                u[static_cast<size_t>(i)] *= options.gain;
            }
            for (int64_t i = 0; i < n; ++i) {
                op[(b * n + i) * kGraphFeatureChannels + 0] = static_cast<float>(degree[static_cast<size_t>(i)]);
                op[(b * n + i) * kGraphFeatureChannels + 1] = static_cast<float>(u[static_cast<size_t>(i)]);
            }
        }
    });
    return out;
}

}  // namespace gmf::models
