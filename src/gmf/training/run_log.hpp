// SPDX-License-Identifier: MIT
// The record of a training run: one EpochRecord per epoch, written after every epoch as
// RUN_DIR/log.csv (a row per epoch, for plotting) and RUN_DIR/log.json (options + every epoch
// with its step losses), both atomically. Torch-free.
#pragma once

#include <cstddef>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gmf::training {

struct EpochRecord {
    int epoch = 0;               // 1-based
    double learning_rate = 0.0;  // used during this epoch
    // Means over the epoch's applied steps; NaN for terms whose weight is 0.
    double loss = std::numeric_limits<double>::quiet_NaN();
    double classification = std::numeric_limits<double>::quiet_NaN();
    double spectral_matching = std::numeric_limits<double>::quiet_NaN();
    double transformation = std::numeric_limits<double>::quiet_NaN();
    double regression = std::numeric_limits<double>::quiet_NaN();
    std::size_t steps = 0;          // optimiser steps taken
    std::size_t skipped_steps = 0;  // batches whose loss or gradient was not finite
    // Sets (pairs of a batch) that had hard negatives (training/hard_negatives.hpp), summed over
    // the epoch; 0 when the hard-negative weight is off.
    std::size_t hard_negative_sets = 0;
    std::vector<double> step_losses;
    // Validation (spec §6 metrics in [0, 1], RE in degrees, TE in metres); validated false when
    // the run has no validation split.
    bool validated = false;
    std::size_t val_pairs = 0;
    std::size_t val_invalid = 0;
    double val_rr = 0, val_scene_rr = 0, val_re_deg = 0, val_te_m = 0;
    double val_ip = 0, val_ir = 0, val_f1 = 0;
    // How well the logits rank the val inliers above the outliers (evaluation::ranking_auc,
    // mean over pairs; 0.5 = chance); NaN in logs written before it was recorded.
    double val_weight_auc = std::numeric_limits<double>::quiet_NaN();
    // The same logits ranking the true inliers against the strongest wrong hypothesis' false
    // matches (evaluation::Summary::hard_auc), over all val pairs and over the `val_outvoted`
    // ones where that hypothesis has at least the truth's inliers; NaN where not measured.
    double val_hard_auc = std::numeric_limits<double>::quiet_NaN();
    double val_hard_auc_outvoted = std::numeric_limits<double>::quiet_NaN();
    std::size_t val_outvoted = 0;
    bool best = false;  // best.pt was written after this epoch
    double train_seconds = 0, val_seconds = 0;
};

nlohmann::json epoch_json(const EpochRecord& r);
// Throws FormatError naming `source` when a field is missing or mistyped.
EpochRecord epoch_from_json(const nlohmann::json& j, const std::string& source);

// Header + one row per epoch; empty cells for NaN.
std::string epochs_csv(const std::vector<EpochRecord>& epochs);

// Writes dir/log.csv and dir/log.json ({"options": options, "epochs": [...]}), atomically.
void write_run_logs(const std::filesystem::path& dir, const nlohmann::json& options,
                    const std::vector<EpochRecord>& epochs);

// How far the run in dir got, from its log.json: the epochs it logged and the epochs its options
// asked for; {-1, -1} when the log is missing or unreadable.
struct RunProgress {
    int epochs_done = -1;
    int epochs_asked = -1;
};
RunProgress read_run_progress(const std::filesystem::path& dir);

}  // namespace gmf::training
