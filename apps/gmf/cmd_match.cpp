// SPDX-License-Identifier: MIT
#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "gmf/core/error.hpp"

namespace gmf::app {

void add_match(CLI::App& app) {
    auto* cmd = app.add_subcommand("match", "(being written in this session)");
    cmd->callback([] { throw gmf::Error("gmf match: not built yet"); });
}

}  // namespace gmf::app
