// SPDX-License-Identifier: MIT
// `gmf evaluate merge FILES...`: the --json files of `gmf evaluate --shard I/N` runs joined into the
// unsharded run's report (evaluation/merge.hpp).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/evaluation/merge.hpp"
#include "gmf/evaluation/report.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/mapped_file.hpp"

namespace gmf::app {

void add_evaluate_merge(CLI::App* evaluate) {
    struct Args {
        std::vector<std::string> files;
        std::string json, markdown;
    };
    auto args = std::make_shared<Args>();
    auto* cmd = evaluate->add_subcommand(
        "merge",
        "merge the --json files of `gmf evaluate --shard I/N` runs into the report of the "
        "unsharded run (same records, same RR/RE/TE/IP/IR/F1; times are the shards' own)");
    cmd->add_option("FILES", args->files, "the N shards' JSON files, in any order")->required();
    cmd->add_option("--json", args->json, "write the merged JSON to this file");
    cmd->add_option("--markdown", args->markdown, "also write the table to this file");
    cmd->callback([args] {
        std::vector<nlohmann::json> shards;
        for (const auto& f : args->files) {
            try {
                shards.push_back(nlohmann::json::parse(io::MappedFile(f).bytes()));
            } catch (const nlohmann::json::exception& e) {
                throw FormatError(f + ": not JSON (" + e.what() + ")");
            }
        }
        const auto merged = evaluation::merge_shards(shards, args->files);
        const std::string table = evaluation::markdown_table(merged.rows);
        std::printf("%s", table.c_str());
        if (!args->markdown.empty()) io::write_file_atomic(args->markdown, table);
        if (!args->json.empty()) io::write_file_atomic(args->json, merged.json.dump(2) + "\n");
    });
}


}  // namespace gmf::app
