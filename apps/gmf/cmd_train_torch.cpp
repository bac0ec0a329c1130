// SPDX-License-Identifier: MIT
// `gmf train`: flags bind to training::TrainOptions (training/trainer.hpp); the optimizer and
// loss defaults are the model's own (spec §5) unless a flag sets them.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <thread>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "train_cli.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::app {

void add_train(CLI::App& app) {
    struct Args {
        training::TrainOptions o;
        double max_rotation_deg = 360.0;
        bool no_augment = false, no_swap = false, no_val = false, quiet = false;
        std::string dataset, out, cache, gmf = "off", image_augment = "none";
        CLI::Option *optimizer = nullptr, *lr = nullptr, *wd = nullptr, *momentum = nullptr;
        CLI::Option *correspondences = nullptr, *val_correspondences = nullptr;
        CLI::Option *w_bce = nullptr, *w_sm = nullptr, *w_t = nullptr, *w_reg = nullptr,
                    *balanced = nullptr;
    };
    auto a = std::make_shared<Args>();
    training::TrainOptions& o = a->o;
    auto* cmd = app.add_subcommand(
        "train",
        "train a learned outlier-rejection backbone on a dataset's train split, validating every "
        "epoch; writes RUN_DIR/best.pt, last.pt, log.csv, log.json (docs/training.md)");
    cmd->add_option("--model", o.model, "backbone")
        ->required()
        ->check(CLI::IsMember(pipeline::learned_method_names()));
    cmd->add_option("--dataset", a->dataset, "a `gmf synth` root (or a 3DMatch-layout root)")
        ->required();
    cmd->add_option("--out", a->out, "run folder (created)")->required();
    cmd->add_flag("--resume", o.resume,
                  "continue the run in --out from last.pt (same options; --epochs may grow)");
    cmd->add_option("--init", o.init_weights,
                    "start from the weights of this checkpoint (same model and widths) in a new "
                    "run: e.g. DGR's classifier trained with --w-t 0, then its Procrustes term; "
                    "a --gmf off checkpoint starts the --gmf on model with its Fusion-2 layers "
                    "as the identity (training/init_weights.hpp)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--epochs", o.epochs, "epochs to train in all")->capture_default_str();
    cmd->add_option("--batch-size", o.batch_size, "pairs per step")->capture_default_str();
    a->correspondences =
        cmd->add_option("--correspondences,--max-correspondences", o.num_correspondences,
                        "correspondences sampled per pair (default 1000; dgr 10000, as its "
                        "features depend on the density)");
    cmd->add_option("--min-inlier-ratio", o.min_inlier_ratio,
                    "sample each training set with at least this share of true inliers where the "
                    "pair has them (curriculum; validation keeps the natural ratio)")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    cmd->add_option("--steps-per-epoch", o.steps_per_epoch,
                    "steps per epoch (0 = ceil(train pairs / batch size))")
        ->capture_default_str();
    a->optimizer = cmd->add_option("--optimizer", o.optimizer,
                                   "adam or sgd (default: the model's; DGR sgd, others adam)")
                       ->check(CLI::IsMember({"adam", "sgd"}));
    a->lr = cmd->add_option("--lr", o.learning_rate, "learning rate (default: adam 1e-4, sgd 0.1)");
    a->wd = cmd->add_option("--weight-decay", o.weight_decay,
                            "weight decay (default: adam 1e-6, sgd 1e-4)");
    a->momentum = cmd->add_option("--momentum", o.momentum, "SGD momentum (default 0.8)");
    cmd->add_option("--lr-decay", o.lr_decay, "learning-rate factor per epoch")
        ->capture_default_str();
    a->w_bce = cmd->add_option("--w-bce", o.losses.classification,
                               "weight of the BCE loss (default 1)");
    a->w_sm = cmd->add_option("--w-sm", o.losses.spectral_matching,
                              "weight of the spectral-matching loss (default: pointdsc 1, else 0)");
    a->w_t = cmd->add_option("--w-t", o.losses.transformation,
                             "weight of the transformation loss (default 0)");
    a->w_reg = cmd->add_option("--w-reg", o.losses.regression,
                               "weight of 3DRegNet's regression loss (default: 3dregnet 1, else 0)");
    cmd->add_option("--hard-negative-weight", o.losses.hard_negative,
                    "beyond the paper: each hard negative (a ground-truth outlier that is an inlier "
                    "of the set's strongest wrong SC²-PCR hypothesis; training/hard_negatives.hpp) "
                    "counts 1 + this in the BCE; 0 = the paper's BCE")
        ->capture_default_str();
    a->balanced = cmd->add_flag("--balanced-bce{true},--plain-bce{false}",
                                o.losses.balanced_classification,
                                "class-balanced BCE (default: 3dregnet balanced, else plain)");
    cmd->add_flag("--no-augment", a->no_augment, "no rotation, translation, noise or swap");
    cmd->add_option("--max-rotation-deg", a->max_rotation_deg,
                    "augmentation: Euler angles in [0, this) about each axis [deg]")
        ->capture_default_str();
    cmd->add_option("--max-translation", o.augment.max_translation,
                    "augmentation: translation per axis within ± this [m]")
        ->capture_default_str();
    cmd->add_option("--max-noise", o.augment.max_noise,
                    "augmentation: point noise per coordinate within ± this [m]")
        ->capture_default_str();
    cmd->add_flag("--no-swap", a->no_swap, "augmentation: never exchange source and target");
    cmd->add_option("--train-split", o.train_split, "split to train on")->capture_default_str();
    cmd->add_option("--val-split", o.val_split, "split to validate on")->capture_default_str();
    cmd->add_flag("--no-val", a->no_val, "no validation (best.pt is then not written)");
    cmd->add_option("--benchmark", o.benchmark, "benchmark folder whose pairs are used")
        ->capture_default_str();
    cmd->add_option("--max-train-pairs", o.max_train_pairs, "use at most this many (0 = all)")
        ->capture_default_str();
    cmd->add_option("--max-val-pairs", o.max_val_pairs, "validate on at most this many (0 = all)")
        ->capture_default_str();
    a->val_correspondences =
        cmd->add_option("--val-correspondences", o.val_correspondences,
                        "correspondences per val pair, 0 = all (default 1000; dgr all)");
    add_named_option(cmd, "--regnet-solver", o.backbone.inference.regnet3d_solver,
                     models::regnet3d_solver_names(),
                     "3dregnet: the solver validation scores with, so best.pt is the best for it: "
                     "regression (its pose head) or svd (as `--regnet-solver svd` at test)");
    cmd->add_option("--cache", a->cache,
                    "correspondence cache folder, shareable between runs (default RUN_DIR/cache)");
    cmd->add_option("--gmf", a->gmf,
                    "GMF image fusion (spec §3): on needs each fragment's cloud_bin_<k>.color.png")
        ->check(CLI::IsMember({"on", "off"}))
        ->capture_default_str();
    cmd->add_option("--image-augment", a->image_augment,
                    "with --gmf on: perturb one view of each training pair: none, even[:MIN-MAX], "
                    "uneven[:MIN-MAX], random[:A], salt[:FRACTION], gaussian[:SIGMA]")
        ->capture_default_str();
    add_train_model_flags(cmd, o);
    cmd->add_option("--voxel", o.fpfh.voxel_size, "FPFH voxel size [m]")->capture_default_str();
    cmd->add_option("--normal-radius", o.fpfh.normal_radius, "normal radius [m]")
        ->capture_default_str();
    cmd->add_option("--feature-radius", o.fpfh.feature_radius, "FPFH radius [m]")
        ->capture_default_str();
    cmd->add_flag("--mutual", o.match.mutual, "keep only mutual nearest neighbours");
    cmd->add_option("--seed", o.seed, "seed of initial weights, batches and augmentation")
        ->capture_default_str();
    o.threads = 0;  // every command: 0 = all cores
    cmd->add_option("--threads", o.threads, "LibTorch threads (0 = all cores)")
        ->capture_default_str();
    cmd->add_flag("--quiet", a->quiet, "no progress bar or epoch lines");
    add_train_stream_flags(cmd, o);

    cmd->callback([a] {
        training::TrainOptions r = a->o;
        if (r.threads == 0)
            r.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        r.dataset = a->dataset;
        r.out = a->out;
        r.cache_dir = a->cache;
        r.progress = !a->quiet;
        r.backbone.gmf = a->gmf == "on";
        r.image_augment = data::ImagePerturbation::parse(a->image_augment);
        r.augment.enabled = !a->no_augment;
        r.augment.swap = !a->no_swap;
        r.augment.max_rotation = a->max_rotation_deg * M_PI / 180.0;
        if (a->no_val) r.val_split.clear();
        // The model's defaults where no flag was given.
        const training::TrainOptions d = training::TrainOptions::for_model(r.model);
        if (!a->optimizer->count()) r.optimizer = d.optimizer;
        if (!a->correspondences->count()) r.num_correspondences = d.num_correspondences;
        if (!a->val_correspondences->count()) r.val_correspondences = d.val_correspondences;
        training::TrainOptions od;
        od.set_optimizer(r.optimizer);
        if (!a->lr->count()) r.learning_rate = od.learning_rate;
        if (!a->wd->count()) r.weight_decay = od.weight_decay;
        if (!a->momentum->count()) r.momentum = od.momentum;
        if (!a->w_bce->count()) r.losses.classification = d.losses.classification;
        if (!a->w_sm->count()) r.losses.spectral_matching = d.losses.spectral_matching;
        if (!a->w_t->count()) r.losses.transformation = d.losses.transformation;
        if (!a->w_reg->count()) r.losses.regression = d.losses.regression;
        if (!a->balanced->count()) {
            r.losses.balanced_classification = d.losses.balanced_classification;
        }
        const int epochs = r.epochs;
        const bool verbose = r.progress;
        const training::TrainResult res =
            training::train(r, [epochs, verbose](const training::EpochRecord& e) {
                if (verbose) print_epoch_line(e, epochs);
            });
        nlohmann::json j = {{"model", r.model},
                            {"epochs", res.epochs.size()},
                            {"best_epoch", res.best_epoch},
                            {"last", res.last.string()},
                            {"train_pairs", res.train_pairs},
                            {"val_pairs", res.val_pairs},
                            {"seconds", res.seconds}};
        if (res.best_epoch > 0) {
            const auto& b = res.epochs[static_cast<size_t>(res.best_epoch - 1)];
            j["best"] = res.best.string();
            j["val_RR"] = b.val_rr;
            j["val_F1"] = b.val_f1;
        }
        std::printf("%s\n", j.dump(2).c_str());
    });
}

}  // namespace gmf::app
