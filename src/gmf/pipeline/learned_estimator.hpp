// SPDX-License-Identifier: MIT
// A trained backbone bound to its weights, as an estimator the pipeline can call like RANSAC:
// `gmf evaluate --model NAME --weights CKPT` and `gmf register --method NAME --weights CKPT`
// build one with make_learned_estimator and hand it to the pipeline. Torch-free header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/models/backbone_config.hpp"

namespace gmf::pipeline {

struct LearnedEstimatorOptions {
    std::string model;               // backbone name (learned_method_names())
    std::filesystem::path weights;   // a `gmf train` checkpoint, or a plain state dict
    // The network of a plain state dict (a checkpoint brings its own): its size, τ of the
    // solver's inlier mask and σ_d of β, in metres, and gmf. backbone.inference (DGR's safeguard:
    // "DGR (s.g)" falls back to RANSAC when Σw < max(200, 0.05·N), spec §4, false is the plain
    // "DGR" row of the paper's tables; 3dregnet's solver: its regression head's pose or weighted
    // Procrustes with relu(tanh(logit)) weights, as pointcn) applies to either; a backbone ignores
    // the choices it does not have.
    models::BackboneConfig backbone;
    // With a checkpoint: refuse one trained with GMF other than backbone.gmf (`--gmf on|off`
    // given). Off: use it as trained.
    bool check_gmf = false;
    // How a GMF model is fed the views (models::ImagePreprocessing; the reference's 160×120).
    int64_t image_width = 160;
    int64_t image_height = 120;
    bool imagenet_normalize = false;
    // The final selection (estimators/safeguard.hpp, issue 16 item 5): the backbone's transform
    // competes with a RANSAC whose samples follow its inlier probabilities (sigmoid of the
    // logits), by the inlier count at τ after a least-squares refit; RegistrationResult::selected
    // says which won. Off is the paper's pure form. Unset = on (what `gmf register` does), except
    // for a dgr with backbone.inference.dgr_safeguard = false: the paper's plain "DGR" asks for
    // the network's answer alone. `gmf evaluate` and `gmf experiment` set it off, so that their
    // "PointDSC", "W" and "Wo" rows stay the paper's forms (--selection safeguard reports the
    // other).
    // Separate from DGR's own safeguard above, which runs first when both are on.
    std::optional<bool> safeguard;
    bool safeguard_on() const {
        return safeguard.value_or(model != "dgr" || backbone.inference.dgr_safeguard);
    }
    // The guided RANSAC of the selection: iterations, confidence, seed, uniform share. Its
    // inlier_threshold is replaced by the model's τ (the checkpoint's, as the solver's mask).
    estimators::RANSACOptions safeguard_ransac;
    int threads = 0;             // LibTorch intra-op threads of each call; 0 = all cores
    std::string device = "cpu";  // a torch::Device string
    void validate() const;       // throws InvalidArgument naming the field
};

// What `register`, `evaluate` and `experiment` (and Python's gmf.register) run for a learned
// `model` with these weights: the selection's guided RANSAC takes the registration's RANSAC
// settings and seed, and τ of a plain state dict (a checkpoint brings its own) is the RANSAC
// inlier threshold. `gmf`: nullopt takes GMF as the checkpoint was trained; true / false
// requires it (check_gmf). The rest (selection, device, threads, inference) keeps its defaults.
LearnedEstimatorOptions learned_estimator_options(const std::string& model,
                                                  const std::filesystem::path& weights,
                                                  const estimators::RANSACOptions& ransac,
                                                  std::uint64_t seed, std::optional<bool> gmf);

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

}  // namespace gmf::pipeline
