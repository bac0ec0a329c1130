// SPDX-License-Identifier: MIT
// `gmf models` lists the models that ship with gmf (the defaults of a learned --method without
// --weights); `gmf models export CKPT OUT` makes a trained checkpoint fit to ship (weights only,
// float16 by default; pipeline/model_export.hpp).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/pipeline/model_export.hpp"
#include "shipped_models.hpp"

namespace gmf::app {

namespace {

// One line per shipped file: what a user needs to pick --method and --gmf.
void list_shipped_models() {
    const auto dir = shipped_models_dir();
    if (dir.empty()) {
        std::printf("no shipped models folder found (set GMF_MODELS_DIR)\n");
        return;
    }
    std::printf("shipped models in %s\n\n", dir.string().c_str());
    std::printf("| --method | --gmf | file | MB | precision | trained on | epoch | weights SHA-256 |\n");
    std::printf("|---|---|---|---:|---|---|---:|---|\n");
    int found = 0;
    for (const auto& m : pipeline::learned_method_names()) {
        for (bool gmf : {false, true}) {
            const auto p = shipped_model(m, gmf);
            if (p.empty()) continue;
            const auto ck = training::read_checkpoint(p);
            const auto& meta = ck.meta;
            std::string data = "-";
            if (meta.contains("options") && meta["options"].contains("dataset")) {
                data = std::filesystem::path(meta["options"]["dataset"].get<std::string>())
                           .filename()
                           .string();
            }
            // read_checkpoint has checked it; "-" for a file written before the hash existed.
            const std::string hash = meta.value(training::kWeightsHashKey, std::string("-"));
            std::printf("| %s | %s | %s | %.1f | %s | %s | %d | %s |\n", m.c_str(),
                        gmf ? "on" : "off", p.filename().string().c_str(),
                        static_cast<double>(std::filesystem::file_size(p)) / 1e6,
                        meta.value("precision", std::string("float32")).c_str(), data.c_str(),
                        meta.value("epoch", 0), hash.c_str());
            ++found;
        }
    }
    if (found == 0) std::printf("(none)\n");
}

}  // namespace

void add_models(CLI::App& app) {
    auto* cmd = app.add_subcommand(
        "models", "list the models shipped with gmf; `gmf models export` makes a checkpoint fit to ship");
    auto* exp = cmd->add_subcommand(
        "export", "write a checkpoint's weights (no optimizer) as float16 or float32, loadable with --weights");
    struct ExportArgs {
        std::string in, out;
        pipeline::ExportOptions options;
    };
    auto a = std::make_shared<ExportArgs>();
    exp->add_option("CKPT", a->in, "a `gmf train` checkpoint (best.pt, last.pt)")->required();
    exp->add_option("OUT", a->out, "file to write")->required();
    exp->add_option("--precision", a->options.precision, "float16 or float32")
        ->check(CLI::IsMember({"float16", "float32"}))
        ->capture_default_str();
    exp->add_flag("--drop-history{false}", a->options.keep_history,
                  "leave the per-epoch training history out of the meta");
    exp->callback([a] {
        const auto r = pipeline::export_model(a->in, a->out, a->options);
        std::printf("wrote %s: %zu tensors, %zu values, %.2f MB, %s, max rounding error %.3g\n",
                    a->out.c_str(), r.tensors, r.parameters, static_cast<double>(r.bytes) / 1e6,
                    a->options.precision.c_str(), r.max_rounding_error);
    });
    cmd->callback([cmd, exp] {
        if (exp->parsed()) return;
        list_shipped_models();
    });
}

}  // namespace gmf::app
