// SPDX-License-Identifier: MIT
// The parts of `gmf train` (cmd_train_torch.cpp) in their own files: the flags of the network
// and of the scene stream, and the line printed after each epoch.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <utility>
#include <vector>

#include "gmf/training/trainer.hpp"
#include "named_option.hpp"

namespace gmf::app {

// The network's flags (--layers, --channels, --sigma-d, --inlier-threshold, the image encoder,
// --gmf-*, --texture-concat, --graph-features), bound to `options`.
void add_train_model_flags(CLI::App* cmd, training::TrainOptions& options);

// --stream and its --stream-* flags, bound to options.stream / options.stream_options.
void add_train_stream_flags(CLI::App* cmd, training::TrainOptions& options);

// One stderr line per epoch (the progress bar shows the steps within it): losses, lr, the val
// metrics and weight AUC, time, [best].
void print_epoch_line(const training::EpochRecord& record, int epochs);

}  // namespace gmf::app
