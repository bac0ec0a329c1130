// SPDX-License-Identifier: MIT
// Flags shared by match, register and evaluate, bound straight to RegisterOptions fields so the
// defaults printed by --help are the library's.
#pragma once

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "learned_methods.hpp"
#include "named_option.hpp"

namespace gmf::app {

// `defaults_note` says where this subcommand's defaults come from when not the ones printed
// (register: its --preset; evaluate: the benchmark), and `mutual_note` what it matches by default,
// so that each --help describes its own subcommand.
inline void add_descriptor_flags(CLI::App* cmd, pipeline::RegisterOptions& o,
                                 const std::string& defaults_note = "",
                                 const std::string& mutual_note =
                                     "default: every nearest neighbour (spec §6, the paper's rows)") {
    cmd->add_option("--voxel", o.fpfh.voxel_size,
                    "voxel size for down-sampling [m]" +
                        (defaults_note.empty() ? std::string() : " (" + defaults_note + ")"))
        ->capture_default_str();
    cmd->add_option("--normal-radius", o.fpfh.normal_radius, "normal estimation radius [m]")
        ->capture_default_str();
    cmd->add_option("--feature-radius", o.fpfh.feature_radius, "FPFH radius [m]")
        ->capture_default_str();
    cmd->add_flag("--mutual,!--no-mutual", o.match.mutual,
                  "keep only mutual nearest neighbours, or (--no-mutual) every source keypoint's "
                  "nearest; " + mutual_note);
    cmd->add_option("--max-correspondences", o.max_correspondences,
                    "sample this many correspondences (0 = all)")
        ->capture_default_str();
    cmd->add_option("--seed", o.seed, "seed of sampling and RANSAC")->capture_default_str();
}

// The estimator flags; a learned --method is bound to its --weights by bind_learned_method in the
// callback (loading a model is too slow and too fallible for a parse-time check).
// `free_space_note` says what --free-space defaults to in this subcommand.
inline void add_estimator_flags(CLI::App* cmd, pipeline::RegisterOptions& o, LearnedFlags& learned,
                                const std::string& free_space_note =
                                    "default: off (the methods' own forms)") {
    std::string names;
    std::vector<std::string> accepted = all_method_names();
    for (const auto& n : accepted) names += (names.empty() ? "" : ", ") + n;
    // A command that starts at "auto" (register) picks the method itself (auto_method).
    const bool automatic = o.method == "auto";
    if (automatic) accepted.insert(accepted.begin(), "auto");
    cmd->add_option("--method,--model", o.method,
                    "estimator: " + std::string(automatic ? "auto (" + auto_method_help() + "), "
                                                          : "") +
                        names + " (learned ones take the shipped model unless --weights)")
        ->capture_default_str()
        ->check(CLI::IsMember(accepted));
    cmd->add_option("--weights", learned.weights,
                    "weights of a learned --method: a `gmf train` checkpoint or a plain state "
                    "dict (default: the model shipped with gmf, see `gmf models`)");
    cmd->add_option("--threads", learned.threads,
                    "a learned method's LibTorch threads (0 = all cores)")
        ->capture_default_str();
    cmd->add_option("--device", learned.device, "torch device of a learned method (cpu, cuda:0)")
        ->capture_default_str();
    cmd->add_option("--gmf", learned.gmf,
                    "a learned method's GMF image fusion: auto = as its checkpoint was trained; "
                    "on/off = the architecture of a plain state dict, or a check of a checkpoint")
        ->check(CLI::IsMember({"auto", "on", "off"}))
        ->capture_default_str();
    cmd->add_flag("--no-safeguard", learned.no_safeguard,
                  "dgr: no RANSAC fallback when the weights are too few (the paper's 'DGR'; "
                  "default 'DGR (s.g)')");
    cmd->add_option("--selection", learned.selection,
                    std::string("a learned method's final transform: safeguard = its own, "
                                "RANSAC's (plain and with samples drawn by its inlier "
                                "probabilities) or SC²-PCR's, whichever has most inliers; pure = "
                                "its solver's alone (the paper's form); auto = ") +
                        (learned.safeguard_by_default ? "safeguard here (pure for dgr with "
                                                        "--no-safeguard)"
                                                      : "pure here"))
        ->check(CLI::IsMember({"auto", "pure", "safeguard"}))
        ->capture_default_str();
    add_named_option(cmd, "--regnet-solver", learned.regnet_solver, models::regnet3d_solver_names(),
                     "3dregnet's transform: regression (its regression head's pose, the "
                     "original's) or svd (weighted Procrustes with its classifier's weights)");
    cmd->add_option("--iterations,--ransac-iterations", o.ransac.max_iterations, "RANSAC iterations")
        ->capture_default_str();
    cmd->add_option("--confidence", o.ransac.confidence, "RANSAC stopping confidence")
        ->capture_default_str();
    cmd->add_option("--inlier-threshold", o.ransac.inlier_threshold,
                    "inlier distance of the estimators [m]")
        ->capture_default_str();
    cmd->add_flag("--free-space,!--no-free-space", o.free_space.enabled,
                  "beyond the paper: re-choose the estimate among SC²-PCR's hypotheses with at "
                  "least half the most inliers, by how little each puts one cloud into the space "
                  "the other's reference camera saw through (clouds in their cameras' frames, "
                  "as RGB-D fragments are; docs/sc2pcr.md); " + free_space_note);
    cmd->add_flag("--icp", o.icp, "refine with point-to-plane ICP on the full clouds");
}

// The settings that shape a registration, as register's and evaluate's --json record them
// (units in the key names); each command adds its own.
inline nlohmann::json registration_options_json(const pipeline::RegisterOptions& o) {
    return {{"voxel_m", o.fpfh.voxel_size},
            {"normal_radius_m", o.fpfh.normal_radius},
            {"feature_radius_m", o.fpfh.feature_radius},
            {"mutual", o.match.mutual},
            {"max_correspondences", o.max_correspondences},
            {"seed", o.seed},
            {"iterations", o.ransac.max_iterations},
            {"confidence", o.ransac.confidence},
            {"inlier_threshold_m", o.ransac.inlier_threshold},
            {"free_space", o.free_space.enabled},
            {"icp", o.icp}};
}

// `o` with the dataset's settings (RegisterOptions::for_dataset: KITTI's 0.3 m FPFH voxel, its
// radii and RANSAC's τ = 0.6 m) in place of the ones among --voxel, --normal-radius,
// --feature-radius and --inlier-threshold that the command line left at their defaults.
inline pipeline::RegisterOptions with_dataset_defaults(const CLI::App& cmd,
                                                       pipeline::RegisterOptions o,
                                                       const std::string& dataset) {
    const pipeline::RegisterOptions d = pipeline::RegisterOptions::for_dataset(dataset);
    if (cmd.count("--voxel") == 0) o.fpfh.voxel_size = d.fpfh.voxel_size;
    if (cmd.count("--normal-radius") == 0) o.fpfh.normal_radius = d.fpfh.normal_radius;
    if (cmd.count("--feature-radius") == 0) o.fpfh.feature_radius = d.fpfh.feature_radius;
    if (cmd.count("--inlier-threshold") == 0) o.ransac.inlier_threshold = d.ransac.inlier_threshold;
    return o;
}

// Reads a cloud for registration: an empty one is bad input, reported with its file name.
inline PointCloud read_registration_cloud(const std::string& path) {
    PointCloud c = io::read_point_cloud(path);
    if (c.empty()) throw FormatError(path + ": the cloud has no points");
    return c;
}

// Runs f, prefixing an error from deep in the pipeline with the cloud it concerns, so the one line
// a user sees names the file.
template <typename F>
auto with_cloud_name(const std::string& path, F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(path + ": " + e.what());
    }
}

}  // namespace gmf::app
