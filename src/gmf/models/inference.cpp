// SPDX-License-Identifier: MIT
#include "gmf/models/inference.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/pixel_projection.hpp"

namespace gmf::models {

namespace {

torch::Device inference_device(torch::nn::Module& m) {
    for (const auto& p : m.parameters()) return p.device();
    return torch::kCPU;
}

}  // namespace

ScopedTorchThreads::ScopedTorchThreads(int n) {
    if (n <= 0) return;
    previous_ = at::get_num_threads();
    at::set_num_threads(n);
}

ScopedTorchThreads::~ScopedTorchThreads() {
    if (previous_ > 0) at::set_num_threads(previous_);
}

estimators::RegistrationResult to_registration_result(const models::BackboneOutput& out,
                                                      int64_t b) {
    estimators::RegistrationResult r;
    const torch::Tensor T = out.T_tgt_src[b].detach().to(torch::kCPU, torch::kFloat64).contiguous();
    auto a = T.accessor<double, 2>();
    for (int row = 0; row < 4; ++row) {
        for (int col = 0; col < 4; ++col) r.T_tgt_src(row, col) = a[row][col];
    }
    const torch::Tensor mask = out.inlier_mask[b].detach().to(torch::kCPU, torch::kBool);
    const auto n = mask.size(0);
    r.inlier_mask.resize(static_cast<size_t>(n));
    auto m = mask.accessor<bool, 1>();
    for (int64_t i = 0; i < n; ++i) {
        r.inlier_mask[static_cast<size_t>(i)] = m[i] ? 1 : 0;
        r.num_inliers += m[i] ? 1 : 0;
    }
    if (out.logits.defined()) {
        // sigmoid(logit) per correspondence, as learned_estimator.cpp reports them.
        const torch::Tensor p =
            torch::sigmoid(out.logits[b].detach().to(torch::kCPU, torch::kFloat64)).contiguous();
        const double* data = p.data_ptr<double>();
        r.inlier_probability.assign(data, data + p.numel());
    }
    const auto k = static_cast<size_t>(b);
    r.valid = k < out.status.size() ? out.status[k].valid : true;
    r.reason = k < out.status.size() ? out.status[k].reason : std::string();
    return r;
}

estimators::RegistrationResult infer_correspondences(models::Backbone& backbone,
                                                     const Correspondences& c,
                                                     const torch::Tensor& src_image,
                                                     const torch::Tensor& tgt_image,
                                                     const ViewCamera* src_camera,
                                                     const ViewCamera* tgt_camera) {
    validate_correspondences(c, "infer_correspondences");
    // The networks compute in float32: a coordinate beyond its range would become Inf there and
    // fail far from the input (the caller names the file).
    constexpr double kFloatMax = 3.4028234663852886e38;
    for (std::size_t i = 0; i < c.size(); ++i) {
        const double m = std::max(c.src[i].cwiseAbs().maxCoeff(), c.tgt[i].cwiseAbs().maxCoeff());
        if (m > kFloatMax) {
            char value[32];
            std::snprintf(value, sizeof value, "%.3g", m);
            throw InvalidArgument("correspondence " + std::to_string(i) + " has a coordinate of " +
                                  value + ", beyond float32's range (3.4e38), in which the "
                                  "learned methods compute");
        }
    }
    if (c.size() < 3) {
        estimators::RegistrationResult r;
        r.inlier_mask.assign(c.size(), 0);
        r.reason = std::to_string(c.size()) + " correspondences; a rigid transform needs 3";
        return r;
    }
    torch::nn::Module& module = backbone.module();
    module.eval();
    torch::NoGradGuard no_grad;
    const torch::Device device = inference_device(module);
    auto input = models::BackboneInput::from_correspondences(c, device);
    const auto as_batch = [&](const torch::Tensor& image) {
        if (!image.defined()) return image;
        return (image.dim() == 3 ? image.unsqueeze(0) : image).to(device);
    };
    input.src_image = as_batch(src_image);
    input.tgt_image = as_batch(tgt_image);
    if ((src_camera == nullptr) != (tgt_camera == nullptr)) {
        throw InvalidArgument("infer_correspondences: give both views' cameras or neither");
    }
    if (src_camera) {
        input.src_pixels = models::project_to_grid(c.src, *src_camera).unsqueeze(0).to(device);
        input.tgt_pixels = models::project_to_grid(c.tgt, *tgt_camera).unsqueeze(0).to(device);
    }
    return to_registration_result(backbone.infer(input), 0);
}

}  // namespace gmf::models
