// SPDX-License-Identifier: MIT
#include "gmf/training/losses.hpp"

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::training {

namespace {

// Per set: mean over the inliers of f(‖T p − q‖²); sets without inliers give 0.
template <typename F>
torch::Tensor inlier_residual_mean(const torch::Tensor& T, const torch::Tensor& src,
                                   const torch::Tensor& tgt, const torch::Tensor& labels, F f) {
    require(T.dim() == 3 && T.size(1) == 4 && T.size(2) == 4 && T.size(0) == src.size(0),
            "loss: T must be [B, 4, 4] with B = ", src.size(0), ", got ", T.sizes());
    const torch::Tensor sq = (models::transform_points(T, src) - tgt).pow(2).sum(-1);  // [B, N]
    const torch::Tensor w = labels.to(sq.scalar_type());
    const torch::Tensor count = w.sum(1);
    const torch::Tensor per_set = (f(sq) * w).sum(1) / torch::clamp_min(count, 1.0);
    return per_set.mean();
}

void check_labels(const torch::Tensor& labels, const torch::Tensor& like, const char* what) {
    require(labels.dim() == 2 && labels.size(0) == like.size(0) && labels.size(1) == like.size(1),
            what, ": labels must be [B, N] = [", like.size(0), ", ", like.size(1), "], got ",
            labels.sizes());
}

void require_weight(double w, const std::string& field) {
    if (!std::isfinite(w) || w < 0) {
        throw InvalidArgument("LossWeights." + field + " = " + std::to_string(w) +
                              ": must be finite and >= 0");
    }
}

}  // namespace

torch::Tensor classification_loss(const torch::Tensor& logits, const torch::Tensor& labels,
                                  bool balanced, const torch::Tensor& weights) {
    check_labels(labels, logits, "classification_loss");
    const torch::Tensor y = labels.to(logits.scalar_type());
    torch::Tensor w;
    if (weights.defined()) {
        check_labels(weights, logits, "classification_loss (weights)");
        w = weights.to(logits.scalar_type());
    }
    if (!balanced) return torch::binary_cross_entropy_with_logits(logits, y, w);
    const torch::Tensor per = torch::binary_cross_entropy_with_logits(
        logits, y, {}, {}, at::Reduction::None);  // [B, N]
    const torch::Tensor wy = w.defined() ? w * y : y, wn = w.defined() ? w * (1 - y) : 1 - y;
    const torch::Tensor pos = (per * wy).sum(1) / torch::clamp_min(wy.sum(1), 1.0);
    const torch::Tensor neg = (per * wn).sum(1) / torch::clamp_min(wn.sum(1), 1.0);
    return (0.5 * pos + 0.5 * neg).mean();
}

torch::Tensor spectral_matching_loss(const torch::Tensor& M, const torch::Tensor& labels) {
    require(M.dim() == 3 && M.size(1) == M.size(2),
            "spectral_matching_loss: M must be "
            "[B, N, N], got ",
            M.sizes());
    check_labels(labels, M, "spectral_matching_loss");
    const torch::Tensor y = labels.to(M.scalar_type());
    torch::Tensor target = y.unsqueeze(2) * y.unsqueeze(1);  // 1 where both are inliers
    target = target * (1 - torch::eye(M.size(1), M.options())).unsqueeze(0);
    return torch::mse_loss(M, target);
}

torch::Tensor transformation_loss(const torch::Tensor& T, const torch::Tensor& src,
                                  const torch::Tensor& tgt, const torch::Tensor& labels) {
    check_labels(labels, src, "transformation_loss");
    return inlier_residual_mean(T, src, tgt, labels, [](const torch::Tensor& sq) { return sq; });
}

torch::Tensor procrustes_loss(const torch::Tensor& T, const torch::Tensor& T_gt,
                              const torch::Tensor& weight_sum, double trans_weight,
                              double min_weight_sum) {
    require(T.dim() == 3 && T.size(1) == 4 && T.size(2) == 4 && T_gt.sizes() == T.sizes(),
            "procrustes_loss: T and T_gt must be [B, 4, 4], got ", T.sizes(), " and ",
            T_gt.sizes());
    require(weight_sum.dim() == 1 && weight_sum.size(0) == T.size(0),
            "procrustes_loss: weight_sum must be [B], got ", weight_sum.sizes());
    const torch::Tensor gt = T_gt.to(T.scalar_type());
    const torch::Tensor R = T.narrow(1, 0, 3).narrow(2, 0, 3);
    const torch::Tensor R_gt = gt.narrow(1, 0, 3).narrow(2, 0, 3);
    const torch::Tensor cos =
        (R.transpose(1, 2).matmul(R_gt).diagonal(0, 1, 2).sum(-1) - 1) / 2;
    const torch::Tensor rot = torch::acos(torch::clamp(cos, -0.999999, 0.999999));
    const torch::Tensor dt = T.narrow(1, 0, 3).select(2, 3) - gt.narrow(1, 0, 3).select(2, 3);
    const torch::Tensor per_set = rot + trans_weight * dt.norm(2, -1);  // [B]
    const torch::Tensor keep = weight_sum.to(T.device()) > min_weight_sum;
    // where, not a product: a skipped set's Procrustes may be NaN, and NaN · 0 is NaN.
    const torch::Tensor kept = torch::where(keep, per_set, torch::zeros_like(per_set));
    return kept.sum() / torch::clamp_min(keep.sum().to(T.scalar_type()), 1.0);
}

torch::Tensor regression_loss(const torch::Tensor& T_regressed, const torch::Tensor& src,
                              const torch::Tensor& tgt, const torch::Tensor& labels) {
    check_labels(labels, src, "regression_loss");
    // sqrt(x + ε): the norm's gradient is infinite at an exact fit.
    return inlier_residual_mean(T_regressed, src, tgt, labels,
                                [](const torch::Tensor& sq) { return torch::sqrt(sq + 1e-12); });
}

LossWeights LossWeights::for_model(const std::string& model) {
    LossWeights w;
    if (model == "pointdsc") return w;
    w.spectral_matching = 0.0;
    if (model == "3dregnet") {
        w.regression = 1.0;
        w.balanced_classification = true;
    }
    if (model == "dgr") w.transformation = 1.0;  // DGR's procrustes_loss_weight
    return w;
}

void LossWeights::validate() const {
    require_weight(classification, "classification");
    require_weight(spectral_matching, "spectral_matching");
    require_weight(transformation, "transformation");
    require_weight(regression, "regression");
    require_weight(hard_negative, "hard_negative");
    if (classification + spectral_matching + transformation + regression <= 0) {
        throw InvalidArgument("LossWeights: every weight is 0; nothing would be trained");
    }
}

LossTerms compute_losses(const models::BackboneOutput& out, const torch::Tensor& T,
                         const models::BackboneInput& input, const torch::Tensor& labels,
                         const LossWeights& weights, const std::string& model,
                         const torch::Tensor& T_gt, const torch::Tensor& weight_sum,
                         const torch::Tensor& hard_negatives) {
    weights.validate();
    torch::Tensor bce_weights;
    if (weights.hard_negative > 0) {
        if (!hard_negatives.defined()) {
            throw InvalidArgument("the hard-negative weight needs the batch's hard negatives "
                                  "(training::attach_hard_negatives)");
        }
        bce_weights = 1 + weights.hard_negative * hard_negatives.to(out.logits.scalar_type());
    }
    LossTerms terms;
    terms.total = torch::zeros({}, out.logits.options());
    const auto add = [&terms](double w, const torch::Tensor& term, double* value) {
        *value = term.item<double>();
        terms.total = terms.total + w * term;
    };
    if (weights.classification > 0) {
        add(weights.classification,
            classification_loss(out.logits, labels, weights.balanced_classification, bce_weights),
            &terms.classification);
    }
    if (weights.spectral_matching > 0) {
        if (!out.similarity.defined()) {
            throw InvalidArgument("the spectral-matching loss needs a feature-similarity matrix "
                                  "M, which backbone '" + model + "' does not give (use --w-sm 0)");
        }
        add(weights.spectral_matching, spectral_matching_loss(out.similarity, labels),
            &terms.spectral_matching);
    }
    if (weights.transformation > 0) {
        if (!T.defined()) {
            throw InvalidArgument("the transformation loss needs the training transform of '" +
                                  model + "'");
        }
        if (model == "dgr") {
            if (!T_gt.defined() || !weight_sum.defined()) {
                throw InvalidArgument("DGR's Procrustes loss needs the batch's ground truth T_gt "
                                      "and each set's weight sum (Backbone::training_weight_sum)");
            }
            add(weights.transformation, procrustes_loss(T, T_gt, weight_sum),
                &terms.transformation);
        } else {
            add(weights.transformation, transformation_loss(T, input.src, input.tgt, labels),
                &terms.transformation);
        }
    }
    if (weights.regression > 0) {
        if (!out.T_regressed.defined()) {
            throw InvalidArgument("the regression loss needs a regressed pose, which backbone '" +
                                  model + "' does not give (use --w-reg 0)");
        }
        add(weights.regression, regression_loss(out.T_regressed, input.src, input.tgt, labels),
            &terms.regression);
    }
    return terms;
}

}  // namespace gmf::training
