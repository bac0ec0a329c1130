// SPDX-License-Identifier: MIT
// `gmf register SRC TGT`: one pair. Stdout is one line for a person (method, whether images were
// fused, correspondences, inliers, RE/TE with --gt, time); --json has everything, with units in
// its key names; --out writes the aligned source, --out-corr the scored correspondences.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/sha256.hpp"
#include "register_report.hpp"
#include "registration_flags.hpp"
#include "view_files.hpp"

namespace gmf::app {

namespace {

struct Args {
    std::string src, tgt, src_image, tgt_image, src_intrinsics, tgt_intrinsics, json, corr, gt,
        out, out_corr, protocol = "3DMatch", preset = "auto";
    bool quiet = false;
    pipeline::RegisterOptions options;
    LearnedFlags learned;
};

bool is_kitti_scan(const std::string& path) {
    return path.size() > 4 && path.compare(path.size() - 4, 4, ".bin") == 0;
}

// --preset: the sensor's descriptor radii and thresholds together, in place of the flags left at
// their defaults. auto = kitti for KITTI .bin scans, else 3dmatch (RGB-D fragments).
std::string apply_preset(const CLI::App& cmd, Args& a) {
    std::string preset = a.preset;
    if (preset == "auto") preset = is_kitti_scan(a.src) || is_kitti_scan(a.tgt) ? "kitti" : "3dmatch";
    const std::string dataset = preset == "kitti" ? "KITTI" : "3DMatch";
    a.options = with_dataset_defaults(cmd, a.options, dataset);
    a.options.sc2pcr = pipeline::RegisterOptions::for_dataset(dataset).sc2pcr;
    // RGB-D fragments: mutual matches lift every method on the real redkitchen pairs (RANSAC-50k's
    // 3DLoMatch RR 25 -> 75, SC²-PCR's 62.5 -> 75, PointDSC's 12.5 -> 37.5) and make each 2-7x
    // faster (docs/training.md "Which correspondences each method should get"). LiDAR scans keep
    // the reference's plain nearest neighbours: nothing here measures mutual matching on KITTI.
    if (cmd.count("--mutual") == 0) a.options.match.mutual = preset == "3dmatch";
    // Given --corr, the clouds may be any (the correspondences carry the geometry), and
    // --selection pure asks for the paper's form alone: no free space then.
    if (cmd.count("--free-space") == 0) {
        a.options.free_space.enabled =
            preset == "3dmatch" && a.corr.empty() && a.learned.selection != "pure";
    }
    if (cmd.count("--protocol") == 0) a.protocol = dataset;
    return preset;
}

}  // namespace

void add_register(CLI::App& app) {
    auto args = std::make_shared<Args>();
    // A user registering one pair wants the best answer: the safeguarded form (--selection).
    args->learned.safeguard_by_default = true;
    // No --method: the best shipped method for the inputs given (auto_method).
    args->options.method = "auto";
    auto* cmd = app.add_subcommand(
        "register",
        "register SRC onto TGT: prints one line (method, correspondences, inliers, RE/TE with "
        "--gt, time); --json FILE gets the 4x4 transform mapping SRC into TGT's frame "
        "(q = R p + t), the inliers and the settings");
    cmd->add_option("SRC", args->src, "source cloud (.ply, .pcd, KITTI .bin)")->required();
    cmd->add_option("TGT", args->tgt, "target cloud (.ply, .pcd, KITTI .bin)")->required();
    cmd->add_option("--src-image", args->src_image,
                    "source colour image: the view a GMF model fuses (read and checked for "
                    "every method; a 16-bit depth PNG is refused)");
    cmd->add_option("--tgt-image", args->tgt_image, "target colour image");
    cmd->add_option("--src-intrinsics", args->src_intrinsics,
                    "the source image's camera-intrinsics.txt (3×3 K; the cloud in that camera's "
                    "frame, as 3DMatch fragments are): for models that read each "
                    "correspondence's pixel (--texture-concat, --gmf-pixel-pe)");
    cmd->add_option("--tgt-intrinsics", args->tgt_intrinsics, "the target image's intrinsics");
    cmd->add_option("--json", args->json,
                    "write the result to this JSON file: transform, inliers, method, weights "
                    "and their SHA-256, the settings, re_deg / te_cm with --gt, time_ms");
    cmd->add_option("--out", args->out,
                    "write SRC mapped into TGT's frame to this .ply or .pcd (colours and normals "
                    "kept)");
    cmd->add_option("--out-corr", args->out_corr,
                    "write the correspondences to this text file: xs ys zs xt yt zt src_index "
                    "tgt_index inlier probability (a learned method's inlier probability; 0/1 "
                    "for a classical one)");
    cmd->add_option("--corr", args->corr,
                    "use these putative correspondences (gmf match output, or 6-column "
                    "'xs ys zs xt yt zt' text) instead of computing FPFH matches");
    cmd->add_option("--gt", args->gt,
                    "ground-truth 4x4 T_tgt_src (text); adds RE/TE and success to the output");
    cmd->add_option("--preset", args->preset,
                    "sensor settings, for the flags not given: 3dmatch (RGB-D fragments: 5 cm "
                    "voxel, radii 10 / 25 cm, τ 10 cm, 3DMatch thresholds), kitti (LiDAR: 30 cm "
                    "voxel, radii 60 cm / 1.5 m, τ 60 cm, KITTI thresholds), auto = kitti for "
                    ".bin inputs, else 3dmatch")
        ->check(CLI::IsMember({"auto", "3dmatch", "kitti"}))
        ->capture_default_str();
    cmd->add_option("--protocol", args->protocol,
                    "success thresholds for --gt: 3DMatch (15°, 30 cm) or KITTI (5°, 60 cm); "
                    "default: the preset's")
        ->check(CLI::IsMember({"3DMatch", "3DLoMatch", "KITTI"}));
    cmd->add_flag("--quiet", args->quiet, "print nothing on success (errors still go to stderr)");
    add_descriptor_flags(cmd, args->options,
                         "these are the 3dmatch preset's; --preset kitti or a .bin input: 0.3, "
                         "radii 0.6 and 1.5, τ 0.6, unless given",
                         "default: mutual with the 3dmatch preset (measured best on the real "
                         "pairs, docs/training.md), every nearest neighbour with kitti");
    add_estimator_flags(cmd, args->options, args->learned,
                        "default: on with the 3dmatch preset (not with --corr or --selection "
                        "pure), off with kitti");
    cmd->callback([args, cmd] {
        const std::string preset = apply_preset(*cmd, *args);
        const auto protocol = evaluation::Protocol::for_dataset(args->protocol);
        std::string method_choice;
        const bool images_given = !args->src_image.empty() && !args->tgt_image.empty();
        if (args->options.method == "auto") {
            const AutoMethod chosen = auto_method(images_given);
            args->options.method = chosen.method;
            method_choice = chosen.reason;
        }
        bind_learned_method(args->options, args->learned);
        args->options.validate();
        // Images are checked even when the method ignores them, so a bad path fails now and
        // not in a later learned run.
        const ViewFiles files{args->src_image, args->tgt_image, args->src_intrinsics,
                              args->tgt_intrinsics};
        const PairViews views = read_view_files(files);
        const bool fused = args->options.estimator.needs_images;
        check_views_for_method(files, views, args->options, !method_choice.empty());
        // Read before the registration runs: a bad --gt file should not cost one.
        std::optional<Eigen::Matrix4d> gt;
        if (!args->gt.empty()) gt = io::read_pose(args->gt);
        const std::string weights_sha256 =
            args->learned.weights_used.empty()
                ? std::string()
                : io::sha256_hex(io::MappedFile(args->learned.weights_used).bytes());
        const auto t0 = std::chrono::steady_clock::now();
        const PointCloud src = read_registration_cloud(args->src);
        const PointCloud tgt = read_registration_cloud(args->tgt);
        pipeline::PairRegistration reg;
        if (!args->corr.empty()) {
            Correspondences c = io::read_correspondences(args->corr);
            // Too few to define a rigid transform is bad input, not an algorithmic failure.
            if (c.size() < 3) {
                throw InvalidArgument(args->corr + ": " + std::to_string(c.size()) +
                                      " correspondences; a rigid transform needs at least 3");
            }
            reg = with_cloud_name(args->corr, [&] {
                return pipeline::register_correspondences(std::move(c), src, tgt, args->options,
                                                          views);
            });
        } else {
            reg = with_cloud_name(args->src + " -> " + args->tgt, [&] {
                return pipeline::register_clouds(src, tgt, args->options, views);
            });
        }
        const double ms = std::chrono::duration<double, std::milli>(
                              std::chrono::steady_clock::now() - t0)
                              .count();
        const auto& r = reg.result;
        if (!args->out.empty()) io::write_point_cloud(args->out, transformed(src, r.T_tgt_src));
        if (!args->out_corr.empty()) {
            io::write_scored_correspondences(args->out_corr, reg.correspondences, r.inlier_mask,
                                             r.inlier_probability);
        }

        RegisterReport report;
        report.options = &args->options;
        report.registration = &reg;
        report.method_choice = method_choice;
        report.weights_used = args->learned.weights_used;
        report.weights_file_sha256 = weights_sha256;
        report.safeguard = args->learned.safeguard();
        report.fused = fused;
        report.images = images_given;
        report.preset = preset;
        report.correspondences_file = args->corr;
        report.gt = gt;
        report.protocol = protocol;
        report.time_ms = ms;
        if (!args->json.empty()) {
            io::write_file_atomic(args->json, register_json(report).dump(2) + "\n");
        }
        if (!r.valid) {
            std::fprintf(stderr, "gmf register: no valid transform: %s\n", r.reason.c_str());
            throw Exit{1};
        }
        if (!args->quiet) std::printf("%s\n", register_summary_line(report).c_str());
    });
}

}  // namespace gmf::app
