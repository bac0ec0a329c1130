// SPDX-License-Identifier: MIT
// `--method NAME --weights CKPT` for the learned backbones on register and evaluate. The binding to
// LibTorch lives in learned_methods_torch.cpp; a build without it (GMF_WITH_TORCH=OFF) knows no
// learned names and says why when one is asked for (learned_methods.cpp).
#pragma once

#include <string>
#include <vector>

#include "gmf/models/backbone_config.hpp"
#include "gmf/pipeline/method_choice.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::app {

struct LearnedFlags {
    std::string weights;        // a `gmf train` checkpoint or a plain state dict
    std::string device = "cpu"; // a torch::Device string
    int threads = 0;            // LibTorch intra-op threads; 0 = all cores
    std::string gmf = "auto";   // --gmf on|off|auto: auto = as the checkpoint was trained
    bool no_safeguard = false;  // DGR without its RANSAC safeguard (the paper's "DGR" row)
    // 3dregnet's transform: its head's pose, or logit-weighted Procrustes.
    models::RegNet3DSolver regnet_solver = models::RegNet3DSolver::kRegression;
    // --selection: a learned method's final transform, "safeguard" (its own or a RANSAC guided by
    // its inlier probabilities, the one with more inliers; estimators/safeguard.hpp), "pure" (its
    // solver's alone, the paper's form) or "auto" = safeguard_by_default, except that dgr's
    // --no-safeguard (the paper's plain "DGR") means pure. safeguard_by_default is set per
    // command before its flags are added: on for register, off for evaluate and experiment,
    // whose learned rows are the paper's.
    std::string selection = "auto";
    bool safeguard_by_default = false;
    // Set by bind_learned_method: the weights file a learned method loaded (--weights or the
    // shipped model); empty for a classical method.
    std::string weights_used;
    bool safeguard() const {
        if (selection != "auto") return selection == "safeguard";
        return safeguard_by_default && !no_safeguard;
    }
};

// The learned backbones this build can run (empty without LibTorch).
std::vector<std::string> learned_method_names();

// Every name `--method` accepts: the classical estimators, then the learned ones.
std::vector<std::string> all_method_names();

// `--method auto`, register's default: pipeline/method_choice.hpp.
using pipeline::auto_method;
using pipeline::auto_method_help;
using pipeline::AutoMethod;

// For a learned options.method, loads its weights and sets options.estimator; without --weights
// it takes the model shipped with gmf (shipped_models.hpp) and is a usage error naming the flag
// when there is none; flags.weights_used records the file. A classical method with --weights is
// a usage error.
void bind_learned_method(pipeline::RegisterOptions& options, LearnedFlags& flags);

}  // namespace gmf::app
