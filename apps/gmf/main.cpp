// SPDX-License-Identifier: MIT
// The `gmf` command: a thin shell over the library. Every failure becomes one line on stderr and a
// non-zero exit (2 = bad input or usage, 1 = the algorithm reported no valid result).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/version.hpp"

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
            diagonal = up;
        }
    }
    return row[b.size()];
}

// "unknown command 'regster'; did you mean 'register'?" in place of CLI11's list of extras.
bool reports_unknown_command(const CLI::App& app, const std::string& word) {
    if (word.empty() || word[0] == '-') return false;
    std::string best;
    std::size_t best_distance = 3;  // suggest only close names
    std::string names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        const std::string& name = sub->get_name();
        if (name == word) return false;
        names += (names.empty() ? "" : ", ") + name;
        const std::size_t d = edit_distance(word, name);
        if (d < best_distance || (name.rfind(word, 0) == 0 && best.empty())) {
            best_distance = std::min(d, best_distance);
            best = name;
        }
    }
    std::fprintf(stderr, "gmf: error: unknown command '%s'%s (commands: %s)\n", word.c_str(),
                 best.empty() ? "" : ("; did you mean '" + best + "'?").c_str(), names.c_str());
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"gmf: multimodal correspondence outlier rejection for 3-D registration"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "gmf " GMF_VERSION_STRING);
    gmf::app::add_synth(app);
    gmf::app::add_match(app);
    gmf::app::add_register(app);
    gmf::app::add_evaluate(app);
#ifdef GMF_WITH_TORCH_COMMANDS
    gmf::app::add_torch_commands(app);
#endif
    if (argc > 1 && reports_unknown_command(app, argv[1])) return 2;
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version exit 0; every usage error exits 2, as the README says (CLI11's
        // own codes are 100-120).
        return app.exit(e) == 0 ? 0 : 2;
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
