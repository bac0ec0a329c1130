// SPDX-License-Identifier: MIT
// One function per verb; each adds its subcommand, binds flags to the Options fields of the library
// call it wraps, and sets the callback. main.cpp is the only place that catches.
#pragma once

namespace CLI {
class App;
}

namespace gmf::app {

// Thrown by a callback to end the program with `code` after it has printed its own message
// (e.g. 1 when registration found no valid transform).
struct Exit {
    int code;
};


void add_synth(CLI::App& app);
void add_match(CLI::App& app);
void add_register(CLI::App& app);
void add_evaluate(CLI::App& app);
void add_evaluate_merge(CLI::App* evaluate);  // `gmf evaluate merge`, under evaluate

// The learned-model subcommands (train, bench, ...), defined in apps/gmf/*_torch.cpp, which are
// compiled only when LibTorch is (GMF_WITH_TORCH_COMMANDS).
void add_torch_commands(CLI::App& app);

}  // namespace gmf::app
