// SPDX-License-Identifier: MIT
// `gmf experiment NAME --data DATA [--models DIR] --out OUT`: the flags of the paper's studies
// (src/gmf/experiments/studies.hpp, timing.hpp), each writing OUT/NAME.md (a table shaped like the
// paper's, also printed), OUT/NAME.json and a self-contained OUT/NAME.html (experiments/report.hpp).
// Models: DIR/<name>.pt or a run folder DIR/<name>/best.pt, where <name> is <model> (Wo),
// <model>+gmf (W), and for the studies e.g. pointdsc-bce, pointdsc+gmf-no-lcpe (docs/experiments.md);
// without --models, the models shipped with gmf. `--train` trains a missing one on the train/val
// splits of --train-data within the --train-* budget, into OUT/models/<name>/.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "commands.hpp"
#include "gmf/experiments/report.hpp"
#include "gmf/experiments/studies.hpp"
#include "gmf/experiments/timing.hpp"
#include "named_option.hpp"
#include "shipped_models.hpp"

namespace gmf::app {

namespace {

namespace fs = std::filesystem;

// The flags that are not ExperimentOptions as they are.
struct ExperimentFlags {
    std::string name;
    experiments::ExperimentOptions o;
    // Paths as strings: CLI11 would read a std::filesystem::path only up to a space.
    std::string data, out, train_data, image_encoder;
    std::string models;                    // empty: the shipped models
    std::string texture_missing = "skip";  // skip | render
    bool quiet = false;
};

}  // namespace

void add_experiment(CLI::App& app) {
    auto a = std::make_shared<ExperimentFlags>();
    auto* cmd = app.add_subcommand(
        "experiment",
        "run one of the paper's studies on a dataset and write NAME.md, NAME.json and NAME.html "
        "(docs/experiments.md)");
    cmd->add_option("name", a->name, "generalization, losses, lighting, noise, ablation or timing")
        ->required()
        ->check(CLI::IsMember(experiments::study_names()));
    cmd->add_option("--data", a->data,
                    "a `gmf prepare` cache, a `gmf synth` root or a folder in the fragment layout")
        ->required();
    cmd->add_option("--models", a->models,
                    "folder of <name>.pt (or <name>/best.pt run folders): <model> (Wo), "
                    "<model>+gmf (W), the studies' variants (docs/experiments.md); default: the "
                    "models shipped with gmf");
    cmd->add_option("--out", a->out, "output folder (created)")->required();
    cmd->add_option("--split", a->o.split, "split of a `gmf synth` root or cache")->capture_default_str();
    cmd->add_option("--benchmark", a->o.benchmark, "3DMatch, 3DLoMatch, KITTI or all")
        ->capture_default_str();
    cmd->add_option("--backbones", a->o.backbones, "backbones of generalization, lighting, noise")
        ->capture_default_str();
    cmd->add_option("--study-backbone", a->o.study_backbone,
                    "the backbone of losses and ablation (the paper: pointdsc for losses, "
                    "3DRegNet for the ablation)")
        ->capture_default_str();
    cmd->add_option("--max-pairs", a->o.max_pairs, "at most this many pairs per benchmark (0 = all)")
        ->capture_default_str();
    cmd->add_option("--max-correspondences", a->o.max_correspondences,
                    "sample every pair's putative correspondences to this many, in every row "
                    "(seeded; 0 = all)")
        ->capture_default_str();
    cmd->add_option("--iterations,--ransac-iterations", a->o.ransac_iterations, "the RANSAC baseline's iterations")
        ->capture_default_str();
    cmd->add_option("--threads", a->o.threads, "LibTorch threads (0 = all cores)")
        ->capture_default_str();
    cmd->add_flag("--train", a->o.train.enabled,
                  "train the models the study needs and --models lacks, into OUT/models/<name>/");
    cmd->add_option("--train-data", a->train_data,
                    "a `gmf synth` root whose train/val splits --train uses (default: --data)");
    cmd->add_option("--train-epochs", a->o.train.epochs, "--train: epochs")->capture_default_str();
    cmd->add_option("--train-steps", a->o.train.steps_per_epoch, "--train: steps per epoch")->capture_default_str();
    cmd->add_option("--train-batch", a->o.train.batch_size, "--train: pairs per step")->capture_default_str();
    cmd->add_option("--train-correspondences", a->o.train.correspondences,
                    "--train: correspondences per pair")
        ->capture_default_str();
    cmd->add_option("--train-layers", a->o.train.layers, "--train: network blocks (0 = the backbone's)")
        ->capture_default_str();
    cmd->add_option("--train-channels", a->o.train.channels, "--train: feature width (0 = the backbone's)")
        ->capture_default_str();
    cmd->add_option("--dgr-channels", a->o.train.dgr_channels, "--train: DGR's ResUNet width C")
        ->capture_default_str();
    cmd->add_option("--train-min-inlier-ratio", a->o.train.min_inlier_ratio,
                    "--train: at least this share of true inliers per training set (curriculum)")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    cmd->add_option("--train-lr", a->o.train.learning_rate,
                    "--train: learning rate (0 = the backbone's default: Adam 1e-4, DGR SGD 0.1)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    cmd->add_option("--train-image-encoder", a->image_encoder,
                    "--train: start the image encoder of the GMF / feature-concatenation variants "
                    "from this file (torchvision resnet34, or a gmf model with an encoder)")
        ->check(CLI::ExistingFile);
    cmd->add_flag("--train-freeze-image-encoder", a->o.train.freeze_image_encoder,
                  "--train: do not train those variants' image encoder");
    cmd->add_option("--seed", a->o.seed, "seed of --train and of timing's sampling")->capture_default_str();
    add_named_option(cmd, "--regnet-solver", a->o.regnet_solver, models::regnet3d_solver_names(),
                     "3dregnet's solver: regression (its pose head) or svd (weighted Procrustes "
                     "of its weights); --train also validates with it");
    cmd->add_option("--timing-sizes", a->o.timing_sizes, "timing: correspondence counts N")
        ->capture_default_str();
    cmd->add_option("--timing-repetitions", a->o.timing_repetitions, "timing: runs per component (median)")
        ->capture_default_str();
    cmd->add_option("--texture-missing", a->texture_missing,
                    "skip the pairs without images, or render their views from the clouds "
                    "(texture-missing mode) and score them too")
        ->check(CLI::IsMember({"skip", "render"}))
        ->capture_default_str();
    cmd->add_flag("--quiet", a->quiet, "no progress output");
    cmd->callback([a] {
        experiments::ExperimentOptions o = a->o;
        o.data = a->data;
        o.out = a->out;
        o.train.data = a->train_data;
        o.train.image_encoder = a->image_encoder;
        if (o.threads == 0) o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        o.models = a->models.empty() ? shipped_models_dir() : fs::path(a->models);
        o.progress = !a->quiet;
        o.render_missing_views = a->texture_missing == "render";
        if (a->name == "timing") {
            const experiments::TimingStudy t = experiments::timing_study(o);
            std::printf("%s", experiments::timing_markdown(t).c_str());
            experiments::write_timing(t, o.out);
            std::fprintf(stderr, "gmf experiment: wrote timing.{md,json,html} in %s\n",
                         o.out.string().c_str());
            return;
        }
        const experiments::ExperimentReport r = experiments::run_study(a->name, o);
        std::printf("%s", experiments::report_markdown(r).c_str());
        experiments::write_report(r, o.out);
        std::fprintf(stderr, "gmf experiment: wrote %s.{md,json,html} in %s\n", a->name.c_str(),
                     o.out.string().c_str());
    });
}

}  // namespace gmf::app
