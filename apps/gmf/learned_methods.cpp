// SPDX-License-Identifier: MIT
#include "learned_methods.hpp"

#include <algorithm>

#include "gmf/core/error.hpp"

namespace gmf::app {

std::vector<std::string> all_method_names() {
    std::vector<std::string> names = pipeline::method_names();
    for (const auto& n : learned_method_names()) names.push_back(n);
    return names;
}

// The README demo's table (3 fresh synthetic scenes, 62 3DMatch-like / 26 3DLoMatch-like pairs)
// decides: RANSAC-50k 85.5 / 34.6 RR, the shipped PointDSC 58.1 / 11.5, PointDSC+GMF 72.6 / 11.5.
// No shipped learned model beats RANSAC yet, with images or without; the campaign's models
// (docs/training.md "The campaign") change these rows when they ship and do.
AutoMethod auto_method(bool with_images) {
    if (with_images) {
        return {"ransac",
                "auto: ransac; with images too, no shipped learned model beats RANSAC-50k on the "
                "project's benchmarks yet (README demo: 85.5 / 34.6 RR against PointDSC+GMF's "
                "72.6 / 11.5)"};
    }
    return {"ransac",
            "auto: ransac, the best shipped method without images on the project's benchmarks "
            "(README demo: 85.5 / 34.6 RR against PointDSC's 58.1 / 11.5)"};
}

std::string auto_method_help() {
    return "the shipped method that scores best for the inputs given: ransac today, with or "
           "without images";
}

#ifndef GMF_WITH_TORCH_COMMANDS
// Without LibTorch there is nothing to bind; the names stay unknown to --method's check, and
// --weights alone is refused so that it is never silently ignored.
std::vector<std::string> learned_method_names() { return {}; }

void bind_learned_method(pipeline::RegisterOptions& options, const LearnedFlags& flags) {
    if (flags.no_safeguard) {
        throw InvalidArgument("--no-safeguard: this gmf was built without LibTorch "
                              "(GMF_WITH_TORCH=OFF), so it has no dgr");
    }
    if (flags.selection != "auto") {
        throw InvalidArgument("--selection " + flags.selection +
                              ": this gmf was built without LibTorch (GMF_WITH_TORCH=OFF), so "
                              "it has no learned methods to select for");
    }
    if (flags.regnet_solver != "regression") {
        throw InvalidArgument("--regnet-solver: this gmf was built without LibTorch "
                              "(GMF_WITH_TORCH=OFF), so it has no 3dregnet");
    }
    if (!flags.weights.empty()) {
        throw InvalidArgument("--weights " + flags.weights +
                              ": this gmf was built without LibTorch (GMF_WITH_TORCH=OFF), so "
                              "it has no learned methods; method '" + options.method +
                              "' takes no weights");
    }
}
#endif

}  // namespace gmf::app
