// SPDX-License-Identifier: MIT
// `--method NAME --weights CKPT` for the learned backbones on register and evaluate. The binding to
// LibTorch lives in learned_methods_torch.cpp; a build without it (GMF_WITH_TORCH=OFF) knows no
// learned names and says why when one is asked for (learned_methods.cpp).
#pragma once

#include <string>
#include <vector>

#include "gmf/pipeline/register_pair.hpp"

namespace gmf::app {

struct LearnedFlags {
    std::string weights;        // a `gmf train` checkpoint or a plain state dict
    std::string device = "cpu"; // a torch::Device string
    int threads = 0;            // LibTorch intra-op threads; 0 = all cores
    std::string gmf = "auto";   // --gmf on|off|auto: auto = as the checkpoint was trained
};

// The learned backbones this build can run (empty without LibTorch).
std::vector<std::string> learned_method_names();

// Every name `--method` accepts: the classical estimators, then the learned ones.
std::vector<std::string> all_method_names();

// For a learned options.method, loads its weights and sets options.estimator; a classical method
// with --weights, or a learned one without, is a usage error naming the flag.
void bind_learned_method(pipeline::RegisterOptions& options, const LearnedFlags& flags);

}  // namespace gmf::app
