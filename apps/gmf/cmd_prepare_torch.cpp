// SPDX-License-Identifier: MIT
// `gmf prepare DATASET --root DIR --out CACHE`: the flags of pipeline/prepare_dataset.hpp, and its
// summary table on stdout.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/core/shard.hpp"
#include "gmf/pipeline/prepare_dataset.hpp"

namespace gmf::app {

namespace {

struct PrepareFlags {
    pipeline::DatasetPreparationOptions o;
    // Paths as strings: CLI11 would read a std::filesystem::path only up to a space.
    std::string root, out, descriptor_root;
    std::string shard = "0/1";
    bool quiet = false;
};

}  // namespace

void add_prepare(CLI::App& app) {
    auto a = std::make_shared<PrepareFlags>();
    auto* cmd = app.add_subcommand(
        "prepare",
        "turn a dataset into the fragment layout + cached correspondences, labels and image "
        "references of every pair, with a summary (resumable; docs/datasets.md)");
    cmd->add_option("dataset", a->o.dataset, "synth, 3dmatch, 3dlomatch, 3dmatch-rgbd or kitti")
        ->required()
        ->check(CLI::IsMember({"synth", "3dmatch", "3dlomatch", "3dmatch-rgbd", "kitti"}));
    cmd->add_option("--root", a->root, "the dataset as distributed (or as `gmf synth` wrote it)")
        ->required();
    cmd->add_option("--out", a->out, "cache folder (created; a rerun resumes)")->required();
    cmd->add_option("--benchmark", a->o.benchmark,
                    "fragment datasets: benchmark folder (3DMatch, 3DLoMatch) or all")
        ->capture_default_str();
    cmd->add_option("--split", a->o.splits, "synth: the splits to prepare (default: all)");
    cmd->add_option("--descriptors", a->o.descriptors,
                    "fpfh (computed here), fcgf or fpfh-npz (read from PointDSC's .npz caches)")
        ->check(CLI::IsMember({"fpfh", "fcgf", "fpfh-npz"}))
        ->capture_default_str();
    cmd->add_option("--descriptor-root", a->descriptor_root,
                    "folder of <scene>/cloud_bin_<k>_<kind>.npz (with --descriptors fcgf)");
    cmd->add_option("--image-rule", a->o.image_rule,
                    "3dmatch-rgbd: each fragment's image: reference (the frame of its camera) or "
                    "coverage (the frame that sees most of it)")
        ->check(CLI::IsMember({"reference", "coverage"}))
        ->capture_default_str();
    cmd->add_option("--kitti-split", a->o.kitti_split, "kitti: train (00-05), val (06-07), test (08-10)")
        ->check(CLI::IsMember({"train", "val", "test"}))
        ->capture_default_str();
    cmd->add_option("--sequences", a->o.sequences, "kitti: these sequences instead of the split's");
    cmd->add_option("--voxel", a->o.voxel,
                    "FPFH voxel [m] (radii 2x and 5x); default 0.05 (3DMatch) or 0.3 (KITTI)");
    cmd->add_option("--shard", a->shard,
                    "prepare the I-th of N contiguous blocks of each benchmark's pairs (I/N, from "
                    "0; 3dmatch-rgbd: fuse that block of each scene's windows, and prepare pairs "
                    "once every fragment is there); writes prepared.shard-I-of-N.json, and the "
                    "unsharded command afterwards writes prepared.json from the caches")
        ->capture_default_str();
    cmd->add_flag("--quiet", a->quiet, "no progress output");
    cmd->callback([a] {
        pipeline::DatasetPreparationOptions o = a->o;
        o.root = a->root;
        o.out = a->out;
        o.descriptor_root = a->descriptor_root;
        o.shard = parse_shard(a->shard);
        o.progress = !a->quiet;
        std::printf("%s", pipeline::preparation_table(pipeline::prepare_dataset(o)).c_str());
    });
}

}  // namespace gmf::app
