// SPDX-License-Identifier: MIT
#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "gmf/core/error.hpp"

namespace gmf::app {

void add_synth(CLI::App& app) {
    auto* cmd = app.add_subcommand("synth", "(being written in this session)");
    cmd->callback([] { throw gmf::Error("gmf synth: not built yet"); });
}

}  // namespace gmf::app
