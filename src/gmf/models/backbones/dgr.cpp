// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/error.hpp"
#include "gmf/geometry/procrustes.hpp"
#include "gmf/models/backbones/dgr.hpp"

namespace gmf::models {

namespace {

void require_dgr(bool ok, const std::string& field, double value, const std::string& why) {
    if (!ok) {
        std::ostringstream s;
        s << "DGROptions." << field << " = " << value << ": " << why;
        throw InvalidArgument(s.str());
    }
}

std::vector<Eigen::Vector3d> dgr_points(const torch::Tensor& t) {  // [N, 3] -> double vectors
    const torch::Tensor c = t.to(torch::kCPU, torch::kFloat64).contiguous();
    const double* p = c.data_ptr<double>();
    std::vector<Eigen::Vector3d> out(static_cast<size_t>(c.size(0)));
    for (size_t i = 0; i < out.size(); ++i)
        out[i] = Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    return out;
}

torch::Tensor dgr_matrix_tensor(const Eigen::Matrix4d& T) {
    torch::Tensor t = torch::empty({4, 4}, torch::kFloat64);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) t[r][c] = T(r, c);
    }
    return t;
}

}  // namespace

DGROptions::DGROptions() {
    ransac_.max_iterations = 80000;   // the reference's num_iterations
    ransac_.inlier_threshold = 0.10;  // 2 v
    gmf_.dim_head(128);               // Fusion-2's head: C = 128 of ResUNetBN2C (dgr.hpp)
}

DGROptions DGROptions::from_config(const BackboneConfig& config) {
    config.validate();
    DGROptions o;
    // num_channels is C of ResUNetBN2C's widths [C/4, C/2, C, 2C] / decoder [C/2, C/2, C/2, C]:
    // the default C = 128 is exactly DGR's 32/64/128/256 and 64/64/64/128, and a smaller C gives
    // a proportionally thinner network (the full one has 236 M parameters; docs/dgr.md).
    const int64_t c = config.num_channels;
    if (c < 4 || c % 4 != 0) {
        throw InvalidArgument("BackboneConfig.num_channels = " + std::to_string(c) +
                              ": DGR needs a positive multiple of 4 (its widths are C/4 … 2C)");
    }
    o.network().channels({c / 4, c / 2, c, 2 * c}).tr_channels({c / 2, c / 2, c / 2, c});
    // GMF's Fusion-2 scales with the bottleneck as in the reference (latent_dim = CHANNELS[4]
    // = 2C, cross_dim_head = CHANNELS[4] / 2 = C): the spec's latent 256 / head 128 at C = 128.
    o.gmf().enabled(config.gmf).fusion1(config.gmf_fusion1).lcpe(config.gmf_lcpe).dim_head(c);
    o.voxel_size(config.inlier_threshold / 2);
    o.ransac().inlier_threshold = config.inlier_threshold;
    return o;
}

void DGROptions::validate() const {
    require_dgr(std::isfinite(voxel_size_) && voxel_size_ > 0, "voxel_size", voxel_size_,
                "must be finite > 0 (m)");
    require_dgr(clip_weight_ >= 0 && clip_weight_ < 1, "clip_weight", clip_weight_,
                "must be in [0, 1)");
    require_dgr(safeguard_min_weight_sum_ >= 0, "safeguard_min_weight_sum",
                safeguard_min_weight_sum_, "must be >= 0");
    require_dgr(safeguard_weight_fraction_ >= 0 && safeguard_weight_fraction_ <= 1,
                "safeguard_weight_fraction", safeguard_weight_fraction_, "must be in [0, 1]");
    require_dgr(inlier_probability_ > 0 && inlier_probability_ < 1, "inlier_probability",
                inlier_probability_, "must be in (0, 1)");
    require_dgr(network_.dimension() == 6, "network.dimension",
                static_cast<double>(network_.dimension()), "DGR's correspondence voxels are 6-D");
    require_dgr(network_.in_channels() == 1, "network.in_channels",
                static_cast<double>(network_.in_channels()), "DGR's input feature is one 1");
    require_dgr(network_.out_channels() == 1, "network.out_channels",
                static_cast<double>(network_.out_channels()), "one logit per correspondence");
    ransac_.validate();
    if (gmf_.enabled()) gmf_.validate();
}

DGRImpl::DGRImpl(const DGROptions& options_) : options(options_) { reset(); }

void DGRImpl::reset() {
    options.validate();
    inlier_model =
        register_module("inlier_model", sparse::ResUNet(options.network(), options.gmf()));
}

DGRForward DGRImpl::forward_detailed(const BackboneInput& input,
                                     const sparse::BottleneckHook& hook) {
    input.validate(6);
    DGRForward out;
    sparse::BottleneckHook bottleneck = hook;
    if (options.gmf().enabled()) {
        validate_gmf_images(input, "DGR (GMF)");
        // F_i once per pair, then Fusion-2 on the bottleneck, set b against F_i[b]; the
        // reference's place: after block4 (and its relu), before conv4_tr.
        out.image_context = inlier_model->image_context(input);
        bottleneck = [this, &out, &hook](const sparse::SparseTensor& s8) {
            sparse::SparseTensor fused = inlier_model->fuse_bottleneck(s8, out.image_context);
            return hook ? hook(fused) : fused;
        };
    }
    const int64_t b = input.batch_size();
    const int64_t n = input.num_corr();
    const torch::Tensor& kernel = inlier_model->conv1->kernel;
    // 6-D points p ⊕ q per correspondence, batch-major; the set index is the batch coordinate.
    const torch::Tensor points = torch::cat({input.src, input.tgt}, 2).reshape({b * n, 6});
    const torch::Tensor batch = torch::arange(b, torch::kInt64).repeat_interleave(n);
    const torch::Tensor ones = torch::ones({b * n, 1}, kernel.options().requires_grad(false));
    sparse::VoxelizedInput voxels =
        sparse::voxelize(points, batch, ones, options.voxel_size(), options.feature_rule());

    out.num_voxels = voxels.tensor.size();
    out.network = inlier_model->forward_detailed(voxels.tensor, bottleneck);
    out.inverse = voxels.inverse;  // on the parameters' device, as `ones`
    out.logits = sparse::slice(out.network.out, out.inverse).reshape({b, n});
    const torch::Tensor f = sparse::slice(out.network.decoder, out.inverse);
    out.features = f.reshape({b, n, f.size(1)}).permute({0, 2, 1});
    return out;
}

BackboneOutput DGRImpl::forward(const BackboneInput& input) {
    DGRForward f = forward_detailed(input);
    BackboneOutput out;
    out.features = f.features;
    out.logits = f.logits;
    return out;
}

torch::Tensor DGRImpl::weights(const torch::Tensor& logits) const {
    const torch::Tensor w = torch::sigmoid(logits);
    // torch::where keeps the graph for the kept weights (in-place clipping would break backward,
    // the reference notes the same in its trainer).
    return torch::where(w < options.clip_weight(), torch::zeros_like(w), w);
}

std::vector<DGRSolution> DGRImpl::solve(const BackboneInput& input,
                                        const torch::Tensor& logits) const {
    const torch::Tensor w_all = weights(logits.detach()).to(torch::kCPU, torch::kFloat64);
    std::vector<DGRSolution> solutions;
    for (int64_t s = 0; s < input.batch_size(); ++s) {
        DGRSolution sol;
        Correspondences c;
        c.src = dgr_points(input.src[s]);
        c.tgt = dgr_points(input.tgt[s]);
        const torch::Tensor ws = w_all[s].contiguous();
        const std::vector<double> w(ws.data_ptr<double>(), ws.data_ptr<double>() + ws.numel());
        for (double v : w) sol.weight_sum += v;
        sol.weight_threshold =
            std::max(options.safeguard_min_weight_sum(),
                     options.safeguard_weight_fraction() * static_cast<double>(c.size()));
        bool need_safeguard = sol.weight_sum < sol.weight_threshold;
        if (!need_safeguard || !options.safeguard()) {
            const geometry::ProcrustesResult p = geometry::weighted_procrustes(c.src, c.tgt, &w);
            sol.T_tgt_src = p.T_tgt_src;
            sol.valid = p.valid;
            sol.reason = p.valid ? "" : "weighted Procrustes: " + p.reason;
            // The reference prints "Falling back to Safeguard" when its SVD fails.
            need_safeguard = !p.valid;
        }
        if (need_safeguard && options.safeguard()) {
            const estimators::RegistrationResult r = estimators::ransac(c, options.ransac());
            sol.used_safeguard = true;
            sol.T_tgt_src = r.T_tgt_src;
            sol.valid = r.valid;
            sol.reason = r.valid ? "" : "safeguard RANSAC: " + r.reason;
        }
        solutions.push_back(std::move(sol));
    }
    return solutions;
}

BackboneOutput DGRImpl::infer(const BackboneInput& input) {
    torch::NoGradGuard no_grad;
    const DGRForward f = forward_detailed(input);
    BackboneOutput out;
    out.features = f.features;
    out.logits = f.logits;
    std::vector<torch::Tensor> T;
    for (const DGRSolution& s : solve(input, f.logits)) {
        T.push_back(dgr_matrix_tensor(s.T_tgt_src));
        out.status.push_back({s.valid, s.reason});
    }
    out.T_tgt_src = torch::stack(T).to(input.src.device(), torch::kFloat32);
    out.inlier_mask = weights(f.logits) > options.inlier_probability();
    return out;
}

InferenceOptions DGRImpl::inference_options() const {
    InferenceOptions o;
    o.dgr_safeguard = options.safeguard();
    return o;
}

void DGRImpl::configure_inference(const InferenceOptions& o) { options.safeguard(o.dgr_safeguard); }

torch::Tensor DGRImpl::training_transform(const BackboneInput& input, const BackboneOutput& out) {
    const torch::Tensor w = weights(out.logits);
    std::vector<torch::Tensor> per_set;
    for (int64_t b = 0; b < input.batch_size(); ++b) {
        per_set.push_back(weighted_procrustes_torch(input.src[b], input.tgt[b], w[b])
                              .to(input.src.scalar_type()));
    }
    return torch::stack(per_set);
}

torch::Tensor DGRImpl::training_weight_sum(const BackboneOutput& out) {
    return weights(out.logits.detach()).sum(1);
}

torch::Tensor weighted_procrustes_torch(const torch::Tensor& src, const torch::Tensor& tgt,
                                        const torch::Tensor& w) {
    if (src.dim() != 2 || src.size(1) != 3 || tgt.sizes() != src.sizes() || w.dim() != 1 ||
        w.size(0) != src.size(0)) {
        std::ostringstream s;
        s << "weighted_procrustes_torch: src " << src.sizes() << ", tgt " << tgt.sizes() << ", w "
          << w.sizes() << "; expected [N, 3], [N, 3], [N]";
        throw InvalidArgument(s.str());
    }
    // The reference normalises by Σ|w| + float32 epsilon, so all-zero weights give R from a zero
    // covariance instead of a division by zero.
    const torch::Tensor x = src.to(torch::kFloat64);
    const torch::Tensor y = tgt.to(torch::kFloat64);
    const torch::Tensor wn = (w.to(torch::kFloat64) / (w.abs().sum().to(torch::kFloat64) +
                                                       std::numeric_limits<float>::epsilon()))
                                 .unsqueeze(1);
    const torch::Tensor mux = (wn * x).sum(0, true);
    const torch::Tensor muy = (wn * y).sum(0, true);
    const torch::Tensor sxy = (y - muy).t().mm(wn * (x - mux));  // [3, 3]
    const auto [u, sv, vh] = torch::linalg::svd(sxy, false, c10::nullopt);
    const double sign = (torch::det(u) * torch::det(vh)).item<double>() < 0 ? -1.0 : 1.0;
    const torch::Tensor d = torch::tensor({1.0, 1.0, sign}, u.options());
    const torch::Tensor R = u.mm(torch::diag(d)).mm(vh);
    const torch::Tensor t = muy.squeeze(0) - R.mv(mux.squeeze(0));
    const torch::Tensor last_row = torch::tensor({0.0, 0.0, 0.0, 1.0}, u.options()).unsqueeze(0);
    return torch::cat({torch::cat({R, t.unsqueeze(1)}, 1), last_row}, 0).to(src.scalar_type());
}

}  // namespace gmf::models
