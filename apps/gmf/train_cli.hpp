// SPDX-License-Identifier: MIT
// The parts of `gmf train` (cmd_train_torch.cpp) in their own files: the flags of the network
// and of the scene stream, and the line printed after each epoch.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <utility>
#include <vector>

#include "gmf/training/trainer.hpp"

namespace gmf::app {

// An option that takes one of `names` and stores the value it names in `target`. The help lists
// the names and the default (CLI11's enum transformer would show and accept their integers).
template <class Enum>
CLI::Option* add_named_option(CLI::App* cmd, const std::string& flag, Enum& target,
                              const std::vector<std::pair<std::string, Enum>>& names,
                              const std::string& help) {
    std::vector<std::string> accepted;
    std::string default_name;
    for (const auto& [name, value] : names) {
        accepted.push_back(name);
        if (value == target) default_name = name;
    }
    return cmd
        ->add_option_function<std::string>(
            flag,
            [&target, names](const std::string& given) {
                for (const auto& [name, value] : names) {
                    if (name == given) target = value;
                }
            },
            help)
        ->check(CLI::IsMember(accepted))
        ->default_str(default_name);
}

// The network's flags (--layers, --channels, --sigma-d, --inlier-threshold, the image encoder,
// --gmf-*, --texture-concat, --graph-features), bound to `options`.
void add_train_model_flags(CLI::App* cmd, training::TrainOptions& options);

// --stream and its --stream-* flags, bound to options.stream / options.stream_options.
void add_train_stream_flags(CLI::App* cmd, training::TrainOptions& options);

// One stderr line per epoch (the progress bar shows the steps within it): losses, lr, the val
// metrics and weight AUC, time, [best].
void print_epoch_line(const training::EpochRecord& record, int epochs);

}  // namespace gmf::app
