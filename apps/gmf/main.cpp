// SPDX-License-Identifier: MIT
// The `gmf` command: a thin shell over the library. Every failure becomes one line on stderr and a
// non-zero exit (2 = bad input or usage, 1 = the algorithm reported no valid result).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "gmf/core/error.hpp"

int main(int argc, char** argv) {
    CLI::App app{"gmf: multimodal correspondence outlier rejection for 3-D registration"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "gmf 0.1.0");
    gmf::app::add_synth(app);
    gmf::app::add_match(app);
    gmf::app::add_register(app);
    gmf::app::add_evaluate(app);
#ifdef GMF_WITH_TORCH_COMMANDS
    gmf::app::add_torch_commands(app);
#endif
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const gmf::app::Exit& e) {
        return e.code;
    } catch (const gmf::Error& e) {
        std::fprintf(stderr, "gmf: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "gmf: error: %s\n", e.what());
        return 2;
    }
    return 0;
}
