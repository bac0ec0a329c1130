// SPDX-License-Identifier: MIT
// The LibTorch half of learned_methods.hpp.
#include <algorithm>
#include <optional>

#include "gmf/core/error.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "learned_methods.hpp"
#include "shipped_models.hpp"

namespace gmf::app {

std::vector<std::string> learned_method_names() { return pipeline::learned_method_names(); }

void bind_learned_method(pipeline::RegisterOptions& options, LearnedFlags& flags) {
    const auto learned = learned_method_names();
    const bool is_learned =
        std::find(learned.begin(), learned.end(), options.method) != learned.end();
    if (!is_learned) {
        if (flags.gmf == "on") {
            throw InvalidArgument("--gmf on: method '" + options.method +
                                  "' is classical and fuses no images (GMF needs a learned "
                                  "--method and its --weights)");
        }
        if (flags.no_safeguard || flags.regnet_solver != models::RegNet3DSolver::kRegression) {
            throw InvalidArgument(std::string(flags.no_safeguard ? "--no-safeguard"
                                                                 : "--regnet-solver") +
                                  ": method '" + options.method +
                                  "' is classical; the flag is for dgr / 3dregnet");
        }
        if (flags.selection != "auto") {
            throw InvalidArgument("--selection " + flags.selection + ": method '" +
                                  options.method +
                                  "' is classical; the flag chooses a learned method's final "
                                  "transform");
        }
        if (!flags.weights.empty()) {
            std::string names;
            for (const auto& n : learned) names += (names.empty() ? "" : ", ") + n;
            throw InvalidArgument("--weights " + flags.weights + ": method '" + options.method +
                                  "' is classical and takes no weights (learned methods: " +
                                  names + ")");
        }
        return;
    }
    std::string weights = flags.weights;
    if (weights.empty()) {
        // The shipped model: --gmf on picks the GMF one, off or auto the plain backbone.
        weights = shipped_model(options.method, flags.gmf == "on").string();
        if (weights.empty()) {
            const auto dir = shipped_models_dir();
            throw InvalidArgument(
                "--method " + options.method + (flags.gmf == "on" ? " --gmf on" : "") +
                ": no model of this kind ships with gmf (" +
                (dir.empty() ? std::string("no models folder found") : "not in " + dir.string()) +
                "); give its weights with --weights CKPT (a `gmf train` checkpoint, e.g. "
                "RUN/best.pt)");
        }
    }
    if (flags.no_safeguard && options.method != "dgr") {
        throw InvalidArgument("--no-safeguard: only dgr has a RANSAC safeguard of its own, not " +
                              options.method +
                              " (every learned method's final selection: --selection pure)");
    }
    if (flags.regnet_solver != models::RegNet3DSolver::kRegression &&
        options.method != "3dregnet") {
        throw InvalidArgument("--regnet-solver " + models::name_of(flags.regnet_solver) +
                              ": only 3dregnet has a choice of solver, not " + options.method);
    }
    pipeline::LearnedEstimatorOptions lo = pipeline::learned_estimator_options(
        options.method, weights, options.ransac, options.seed,
        flags.gmf == "auto" ? std::nullopt : std::optional<bool>(flags.gmf == "on"));
    lo.backbone.inference.dgr_safeguard = !flags.no_safeguard;
    lo.backbone.inference.regnet3d_solver = flags.regnet_solver;
    lo.safeguard = flags.safeguard();
    lo.device = flags.device;
    lo.threads = flags.threads;
    options.estimator = pipeline::make_learned_estimator(lo);
    flags.weights_used = weights;
}

}  // namespace gmf::app
