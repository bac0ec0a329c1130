// SPDX-License-Identifier: MIT
// `gmf evaluate`: a method over every pair of a benchmark (pipeline/evaluate_dataset.hpp), its
// table on stdout and everything in --json; `gmf evaluate merge` is cmd_evaluate_merge.cpp.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evaluate_report.hpp"
#include "gmf/core/shard.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/evaluation/report.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"
#include "registration_flags.hpp"

namespace gmf::app {

void add_evaluate(CLI::App& app) {
    struct Args {
        std::string dataset, split = "test", benchmark = "3DMatch", json, markdown, protocol,
            shard = "0/1";
        std::size_t max_pairs = 0;
        bool quiet = false, with_images_only = false, keep_going = false;
        std::string perturb = "none", perturb_view = "tgt", texture_missing = "error";
        pipeline::RegisterOptions options;
        LearnedFlags learned;
    };
    auto args = std::make_shared<Args>();
    auto* cmd = app.add_subcommand(
        "evaluate",
        "run a method over every pair of a benchmark in the 3DMatch layout and print RR, RE, TE, "
        "IP, IR, F1 (spec §6)");
    cmd->add_option("--dataset", args->dataset,
                    "dataset root: a `gmf synth` output, or a folder with fragments/ and "
                    "benchmarks/ (required unless `merge`)");
    cmd->add_option("--split", args->split, "split of a `gmf synth` dataset")
        ->capture_default_str();
    cmd->add_option("--benchmark", args->benchmark,
                    "benchmark folder (3DMatch, 3DLoMatch) or 'all'")
        ->capture_default_str();
    cmd->add_option("--protocol", args->protocol,
                    "thresholds: 3DMatch or KITTI (default: from the benchmark name)");
    cmd->add_option("--max-pairs", args->max_pairs, "evaluate at most this many pairs (0 = all)")
        ->capture_default_str();
    cmd->add_option("--shard", args->shard,
                    "evaluate the I-th of N contiguous blocks of each benchmark's pairs (I/N, "
                    "from 0); `gmf evaluate merge` joins the N --json files")
        ->capture_default_str();
    cmd->add_option("--json", args->json,
                    "write {RR, RE, TE, IP, IR, F1, pairs, ...} and every pair to this file");
    cmd->add_option("--markdown", args->markdown, "also write the table to this file");
    cmd->add_flag("--with-images-only", args->with_images_only,
                  "evaluate only the pairs whose two fragments have a colour image "
                  "(cloud_bin_<k>.color.{png,jpg}); a benchmark left empty is skipped");
    cmd->add_option("--perturb-image", args->perturb,
                    "robustness study: perturb one view of each pair for a GMF model: none, "
                    "even[:MIN-MAX], uneven[:MIN-MAX], random[:A], salt[:FRACTION], gaussian[:SIGMA] "
                    "(e.g. even:0.3-1.8; seeded per pair)")
        ->capture_default_str();
    cmd->add_option("--perturb-view", args->perturb_view, "which view --perturb-image changes")
        ->check(CLI::IsMember({"src", "tgt"}))
        ->capture_default_str();
    cmd->add_option("--texture-missing", args->texture_missing,
                    "a GMF model on a fragment without an image: error, or render one from the "
                    "cloud into a virtual camera (colours, else shaded normals)")
        ->check(CLI::IsMember({"error", "render"}))
        ->capture_default_str();
    cmd->add_flag("--quiet", args->quiet, "no progress output");
    cmd->add_flag("--keep-going", args->keep_going,
                  "a pair whose files cannot be read or processed counts as a failure (its "
                  "error on stderr and in --json) and the others still run; default: stop at it");
    add_descriptor_flags(cmd, args->options,
                         "on a KITTI benchmark: 0.3, radii 0.6 and 1.5, RANSAC τ 0.6, unless "
                         "given");
    add_estimator_flags(cmd, args->options, args->learned);
    add_evaluate_merge(cmd);
    cmd->callback([args, cmd] {
        if (cmd->get_subcommands().size() > 0) return;  // `merge` ran
        if (args->dataset.empty()) throw InvalidArgument("--dataset is required");
        const Shard shard = parse_shard(args->shard);
        bind_learned_method(args->options, args->learned);
        // The final selection's winner of each call, in call order (evaluate_dataset estimates the
        // pairs one after another), for the JSON: which hypothesis each pair kept.
        const bool safeguard = args->options.estimator && args->learned.safeguard();
        auto selected = std::make_shared<std::vector<std::string>>();
        if (safeguard) {
            auto inner = args->options.estimator.function;
            args->options.estimator.function = [inner, selected](const Correspondences& c,
                                                                 const PairViews& views) {
                estimators::RegistrationResult r = inner(c, views);
                selected->push_back(r.selected);
                return r;
            };
        }
        const data::ImagePerturbation perturbation = data::ImagePerturbation::parse(args->perturb);
        if (perturbation.kind != data::PerturbationKind::none &&
            !args->options.estimator.needs_images) {
            throw InvalidArgument("--perturb-image " + args->perturb + ": method '" +
                                  args->options.method + "' looks at no image (a GMF model does)");
        }
        const auto root = data::resolve_split(args->dataset, args->split);
        std::vector<std::string> benches;
        if (args->benchmark == "all") {
            benches = data::FragmentDataset::benchmarks(root);
        } else {
            benches = {args->benchmark};
        }
        std::vector<evaluation::ReportRow> rows;
        std::vector<evaluation::PairResult> all_pairs;
        std::vector<std::string> all_benchmarks;  // parallel to all_pairs
        std::vector<double> all_rss;  // MiB after each pair, parallel to all_pairs
        std::size_t errors = 0;
        std::vector<std::string> all_selected;  // parallel to all_pairs when the counts agree
        bool selected_per_pair = true;
        nlohmann::json per_bench = nlohmann::json::object();
        for (const auto& b : benches) {
            data::FragmentDatasetOptions dopt;
            dopt.benchmark = b;
            dopt.max_pairs = args->max_pairs;
            dopt.with_images_only = args->with_images_only;
            dopt.shard = shard;
            const data::FragmentDataset ds(root, dopt);
            if (ds.pairs().empty() && args->with_images_only) {
                std::fprintf(stderr, "gmf evaluate: %s: no pair with two images; skipped\n",
                             b.c_str());
                continue;
            }
            pipeline::EvaluateOptions eopt;
            const std::string dataset =
                args->protocol.empty() ? evaluation::dataset_for_benchmark(b) : args->protocol;
            eopt.registration = with_dataset_defaults(*cmd, args->options, dataset);
            eopt.protocol = evaluation::Protocol::for_dataset(dataset);
            eopt.progress = !args->quiet;
            eopt.keep_going = args->keep_going;
            eopt.view_perturbation = perturbation;
            eopt.perturbed_view = args->perturb_view == "src" ? 0 : 1;
            eopt.render_missing_views = args->texture_missing == "render";
            selected->clear();
            const auto result = pipeline::evaluate_dataset(ds, eopt);
            const EvaluateRun run{&args->options,    safeguard, perturbation, args->perturb_view, b,
                                  eopt.protocol.name, &result,  *selected};
            const std::string label = evaluate_label(run);
            rows.push_back({label, result.summary});
            evaluation::add_repeated_rows(label, result.pairs, &rows);
            per_bench[b] = evaluate_benchmark_json(run);
            errors += result.errors;
            all_pairs.insert(all_pairs.end(), result.pairs.begin(), result.pairs.end());
            all_benchmarks.insert(all_benchmarks.end(), result.pairs.size(), b);
            all_rss.insert(all_rss.end(), result.rss_mib.begin(), result.rss_mib.end());
            if (selected->size() == result.pairs.size()) {
                all_selected.insert(all_selected.end(), selected->begin(), selected->end());
            } else {
                selected_per_pair = false;
            }
        }
        const std::string table = evaluation::markdown_table(rows);
        std::printf("%s", table.c_str());
        if (errors > 0) {
            std::fprintf(stderr,
                         "gmf evaluate: %zu pair(s) could not be read or processed; they count as "
                         "failures (each one's error is on stderr above and in --json)\n",
                         errors);
        }
        if (!args->markdown.empty()) io::write_file_atomic(args->markdown, table);
        if (!args->json.empty()) {
            nlohmann::json j = evaluation::summary_json(evaluation::summarize(all_pairs));
            j["method"] = args->options.method;
            if (args->options.estimator) j["selection"] = safeguard ? "safeguard" : "pure";
            j["dataset"] = root.string();
            // What makes two runs shards of one (evaluate merge checks it).
            j["options"] = registration_options_json(args->options);
            j["options"].update({{"split", args->split},
                                 {"benchmark", args->benchmark},
                                 {"protocol", args->protocol},
                                 {"max_pairs", args->max_pairs},
                                 {"with_images_only", args->with_images_only},
                                 {"perturb_image", args->perturb},
                                 {"perturb_view", args->perturb_view},
                                 {"texture_missing", args->texture_missing},
                                 {"weights", args->learned.weights_used}});
            j["shard"] = {{"index", shard.index}, {"count", shard.count}};
            j["benchmarks"] = per_bench;
            j["errors"] = errors;
            nlohmann::json pj = nlohmann::json::array();
            for (std::size_t k = 0; k < all_pairs.size(); ++k) {
                nlohmann::json p = evaluation::pair_json(all_pairs[k]);
                p["benchmark"] = all_benchmarks[k];
                if (safeguard && selected_per_pair) p["selected"] = all_selected[k];
                if (k < all_rss.size()) p["rss_mib"] = all_rss[k];
                pj.push_back(p);
            }
            j["per_pair"] = pj;
            io::write_file_atomic(args->json, j.dump(2) + "\n");
        }
    });
}

}  // namespace gmf::app
