// SPDX-License-Identifier: MIT
// A trained backbone bound to its weights, as an estimator the pipeline can call like RANSAC:
// `gmf evaluate --model NAME --weights CKPT` and `gmf register --method NAME --weights CKPT`
// build one with make_learned_estimator and hand it to the pipeline. Torch-free header.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::training {

struct LearnedEstimatorOptions {
    std::string model;               // backbone name (learned_method_names())
    std::filesystem::path weights;   // a `gmf train` checkpoint, or a plain state dict
    // Used only for plain state dicts (a checkpoint brings its own): τ of the solver's inlier
    // mask and σ_d of β, in metres, and the network size.
    double inlier_threshold = 0.10;
    double sigma_d = 0.10;
    int64_t num_layers = 12;
    int64_t num_channels = 128;
    // GMF: unset = as the checkpoint was trained (off for a plain state dict); set = the
    // architecture of a plain state dict, and for a checkpoint a check that it was trained so.
    std::optional<bool> gmf;
    // How a GMF model is fed the views (models::ImagePreprocessing; the reference's 160×120).
    int64_t image_width = 160;
    int64_t image_height = 120;
    bool imagenet_normalize = false;
    // DGR only: "DGR (s.g)" falls back to RANSAC when Σw < max(200, 0.05·N) (spec §4); false is
    // the plain "DGR" row of the paper's tables. Ignored by the other backbones.
    bool dgr_safeguard = true;
    // 3dregnet only: the transform infer() returns, "regression" (its regression head's pose, the
    // original's) or "svd" (weighted Procrustes with relu(tanh(logit)) weights, as pointcn).
    // Ignored by the other backbones.
    std::string regnet3d_solver = "regression";
    // The final selection (estimators/safeguard.hpp, issue 16 item 5): the backbone's transform
    // competes with a RANSAC whose samples follow its inlier probabilities (sigmoid of the
    // logits), by the inlier count at τ after a least-squares refit; RegistrationResult::selected
    // says which won. Off is the paper's pure form. Unset = on (what `gmf register` does), except
    // for a dgr with dgr_safeguard = false: the paper's plain "DGR" asks for the network's
    // answer alone. `gmf evaluate` and `gmf experiment` set it off, so that their "PointDSC",
    // "W" and "Wo" rows stay the paper's forms (--selection safeguard reports the other).
    // Separate from DGR's own safeguard above, which runs first when both are on.
    std::optional<bool> safeguard;
    bool safeguard_on() const { return safeguard.value_or(model != "dgr" || dgr_safeguard); }
    // The guided RANSAC of the selection: iterations, confidence, seed, uniform share. Its
    // inlier_threshold is replaced by the model's τ (the checkpoint's, as the solver's mask).
    estimators::RANSACOptions safeguard_ransac;
    int threads = 0;             // LibTorch intra-op threads of each call; 0 = all cores
    std::string device = "cpu";  // a torch::Device string
    void validate() const;       // throws InvalidArgument naming the field
};

// One call per correspondence set; returns the backbone's transform, its inlier mask (one flag per
// correspondence) and valid = false with the reason when its solver found none, or when the
// correspondences it selected (its mask and the rows its classifier accepts) are coincident or
// collinear, which leaves the rotation undetermined (estimators::learned_selection_degeneracy;
// in both forms). With options.safeguard, the selection's winner (selected = learned|ransac).
using estimators::CorrespondenceEstimator;

// Loads the weights once (IoError/FormatError naming the file, InvalidArgument for an unknown
// model or a checkpoint of another model) and returns the estimator. Calls are serialised: it
// may be shared, not run in parallel.
CorrespondenceEstimator make_learned_estimator(const LearnedEstimatorOptions& options);

// The backbones a learned estimator can be made of, sorted.
std::vector<std::string> learned_method_names();

}  // namespace gmf::training
