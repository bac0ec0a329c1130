// SPDX-License-Identifier: MIT
// What the parity suites (parity_pointdsc, parity_gmf) share: the tolerances the fixtures' READMEs
// promise a float32 port, and the differences they are measured by.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <string>
#include <vector>

#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::models::parity {

constexpr double kFeatureRtol = 1e-4;    // features and logits, relative to max |reference|
constexpr double kTransformAtol = 1e-5;  // 4×4 transforms, absolute

struct Diff {
    double max_abs = 0;   // max |a − b|
    double normwise = 0;  // max |a − b| / max |b|, the READMEs' conditioning measure
};

inline Diff diff(const torch::Tensor& actual, const torch::Tensor& expected) {
    const torch::Tensor a = actual.detach().cpu().to(torch::kFloat64);
    const torch::Tensor b = expected.detach().cpu().to(torch::kFloat64);
    EXPECT_EQ(a.sizes(), b.sizes());
    Diff d;
    d.max_abs = (a - b).abs().max().item<double>();
    d.normwise = d.max_abs / b.abs().max().item<double>();
    return d;
}

// max |a − b| / max |b| alone (the parity tests' measure), for the tests that compare two forms.
inline double normwise(const torch::Tensor& a, const torch::Tensor& b) { return diff(a, b).normwise; }

// The values of an integer tensor (seeds, labels), flattened.
inline std::vector<int64_t> ints(const torch::Tensor& t) {
    const torch::Tensor c = t.detach().cpu().to(torch::kInt64).contiguous().reshape({-1});
    return {c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + c.numel()};
}

inline std::vector<int64_t> sorted(std::vector<int64_t> v) {
    std::sort(v.begin(), v.end());
    return v;
}

// A PointDSC built with `options`, loaded with a fixture's weights.pt (already read) and in eval
// mode, as each suite builds its dense and tiled models.
inline PointDSC load_model(const PointDSCOptions& options, const TensorDict& weights) {
    PointDSC model(options);
    load_state_dict(*model, weights, "weights.pt");
    model->eval();
    return model;
}

}  // namespace gmf::models::parity
