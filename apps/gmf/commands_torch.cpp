// SPDX-License-Identifier: MIT
// The learned-model subcommands (compiled with LibTorch only; main.cpp calls this when
// GMF_WITH_TORCH_COMMANDS is defined). Each line is a real subcommand.
#include <CLI/CLI.hpp>

#include "commands.hpp"

namespace gmf::app {

void add_train(CLI::App& app);    // cmd_train_torch.cpp
void add_prepare(CLI::App& app);  // cmd_prepare_torch.cpp
void add_experiment(CLI::App& app);  // cmd_experiment_torch.cpp
void add_models(CLI::App& app);      // cmd_models_torch.cpp

void add_torch_commands(CLI::App& app) {
    add_prepare(app);
    add_experiment(app);
    add_models(app);
    add_train(app);
}

}  // namespace gmf::app
