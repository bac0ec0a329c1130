// SPDX-License-Identifier: MIT
#include <algorithm>

#include "gmf/core/error.hpp"
#include "gmf/experiments/studies.hpp"

namespace gmf::experiments {

const std::vector<std::string>& study_names() {
    static const std::vector<std::string> names = {"generalization", "losses", "lighting",
                                                   "noise",          "ablation", "timing"};
    return names;
}

ExperimentReport run_study(const std::string& name, const ExperimentOptions& options) {
    if (name == "generalization") return generalization_study(options);
    if (name == "losses") return losses_study(options);
    if (name == "ablation") return ablation_study(options);
    if (name == "lighting") return lighting_study(options);
    if (name == "noise") return noise_study(options);
    std::string known;
    for (const auto& n : study_names()) {
        if (n != "timing") known += (known.empty() ? "" : ", ") + n;
    }
    throw InvalidArgument("run_study: '" + name + "' is not a study with rows (" + known +
                          "; timing: experiments/timing.hpp)");
}

ExperimentReport study_report(const ExperimentOptions& o, const std::string& name,
                              const std::string& intro) {
    o.validate();
    ExperimentReport r;
    r.name = name;
    r.data = o.data.string();
    r.intro = intro;
    if (o.max_correspondences > 0) {
        r.settings += " Every pair's putative correspondences are sampled to " +
                      std::to_string(o.max_correspondences) + ".";
    }
    if (o.regnet_solver != models::RegNet3DSolver::kRegression) {
        r.settings += " 3dregnet uses its " + models::name_of(o.regnet_solver) + " solver.";
    }
    r.settings_json = {{"ransac_iterations", o.ransac_iterations},
                       {"max_correspondences", o.max_correspondences},
                       {"regnet_solver", models::name_of(o.regnet_solver)}};
    return r;
}

}  // namespace gmf::experiments
