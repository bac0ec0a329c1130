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

#ifndef GMF_WITH_TORCH_COMMANDS
// Without LibTorch there is nothing to bind; the names stay unknown to --method's check, and
// --weights alone is refused so that it is never silently ignored.
std::vector<std::string> learned_method_names() { return {}; }

void bind_learned_method(pipeline::RegisterOptions& options, LearnedFlags& flags) {
    if (flags.no_safeguard) {
        throw InvalidArgument("--no-safeguard: this gmf was built without LibTorch "
                              "(GMF_WITH_TORCH=OFF), so it has no dgr");
    }
    if (flags.selection != "auto") {
        throw InvalidArgument("--selection " + flags.selection +
                              ": this gmf was built without LibTorch (GMF_WITH_TORCH=OFF), so "
                              "it has no learned methods to select for");
    }
    if (flags.regnet_solver != models::RegNet3DSolver::kRegression) {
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
