// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "train_cli.hpp"

namespace gmf::app {

namespace {

std::string train_percent(double v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.1f%%", 100 * v);
    return buf;
}

std::string train_number(double v, const char* fmt = "%.4f") {
    if (!std::isfinite(v)) return "-";
    char buf[32];
    std::snprintf(buf, sizeof buf, fmt, v);
    return buf;
}

}  // namespace

void print_epoch_line(const training::EpochRecord& r, int epochs) {
    std::string line = "epoch " + std::to_string(r.epoch) + "/" + std::to_string(epochs) +
                       ": loss " + train_number(r.loss);
    const std::pair<const char*, double> terms[] = {{"bce", r.classification},
                                                    {"sm", r.spectral_matching},
                                                    {"t", r.transformation},
                                                    {"reg", r.regression}};
    std::string parts;
    for (const auto& [name, v] : terms) {
        if (std::isfinite(v)) parts += std::string(parts.empty() ? "" : " ") + name + " " +
                                       train_number(v);
    }
    if (!parts.empty()) line += " (" + parts + ")";
    line += " lr " + train_number(r.learning_rate, "%.3g");
    if (r.skipped_steps) line += " skipped " + std::to_string(r.skipped_steps);
    if (r.hard_negative_sets) line += " hard-negative sets " + std::to_string(r.hard_negative_sets);
    if (r.validated) {
        line += " | val RR " + train_percent(r.val_rr) + " IP " + train_percent(r.val_ip) +
                " IR " + train_percent(r.val_ir) + " F1 " + train_percent(r.val_f1);
        // Whether the logits rank the inliers first (0.5 = chance; docs/training.md).
        if (std::isfinite(r.val_weight_auc)) line += " AUC " + train_number(r.val_weight_auc, "%.3f");
        // The same against the strongest wrong hypothesis' false matches, and on the pairs where
        // that hypothesis outvotes the truth (below 0.5: the model prefers the wrong set).
        if (std::isfinite(r.val_hard_auc)) {
            line += " hard " + train_number(r.val_hard_auc, "%.3f");
            if (r.val_outvoted) {
                line += " (" + train_number(r.val_hard_auc_outvoted, "%.3f") + " on " +
                        std::to_string(r.val_outvoted) + " outvoted)";
            }
        }
    }
    line += " | " + train_number(r.train_seconds + r.val_seconds, "%.1f") + " s";
    if (r.best) line += " [best]";
    std::fprintf(stderr, "%s\n", line.c_str());
}


}  // namespace gmf::app
