// SPDX-License-Identifier: MIT
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "registration_flags.hpp"

namespace gmf::app {

void add_register(CLI::App& app) {
    struct Args {
        std::string src, tgt, src_image, tgt_image, src_intrinsics, tgt_intrinsics, json, corr, gt,
            protocol = "3DMatch";
        pipeline::RegisterOptions options;
        LearnedFlags learned;
    };
    auto args = std::make_shared<Args>();
    // A user registering one pair wants the best answer: the safeguarded form (--selection).
    args->learned.safeguard_by_default = true;
    // No --method: the best shipped method for the inputs given (auto_method).
    args->options.method = "auto";
    auto* cmd = app.add_subcommand(
        "register",
        "register SRC onto TGT; prints {\"transform\", \"inliers\", \"num_correspondences\", "
        "\"time_ms\"} where the 4x4 transform maps SRC points into TGT's frame (q = R p + t)");
    cmd->add_option("SRC", args->src, "source cloud (.ply, .pcd, .bin)")->required();
    cmd->add_option("TGT", args->tgt, "target cloud (.ply, .pcd, .bin)")->required();
    cmd->add_option("--src-image", args->src_image,
                    "source colour image: the view a GMF model fuses (read and checked for "
                    "every method)");
    cmd->add_option("--tgt-image", args->tgt_image, "target colour image");
    cmd->add_option("--src-intrinsics", args->src_intrinsics,
                    "the source image's camera-intrinsics.txt (3×3 K; the cloud in that camera's "
                    "frame, as 3DMatch fragments are): for models that read each "
                    "correspondence's pixel (--texture-concat, --gmf-pixel-pe)");
    cmd->add_option("--tgt-intrinsics", args->tgt_intrinsics, "the target image's intrinsics");
    cmd->add_option("--json", args->json, "also write the result to this JSON file");
    cmd->add_option("--corr", args->corr,
                    "use these putative correspondences (gmf match output, or 6-column "
                    "'xs ys zs xt yt zt' text) instead of computing FPFH matches");
    cmd->add_option("--gt", args->gt,
                    "ground-truth 4x4 T_tgt_src (text); adds RE/TE and success to the output");
    cmd->add_option("--protocol", args->protocol,
                    "success thresholds for --gt: 3DMatch (15°, 30 cm) or KITTI (5°, 60 cm)")
        ->capture_default_str();
    add_descriptor_flags(cmd, args->options);
    add_estimator_flags(cmd, args->options, args->learned);
    cmd->callback([args] {
        const auto protocol = evaluation::Protocol::for_dataset(args->protocol);
        std::string method_choice;
        if (args->options.method == "auto") {
            const AutoMethod chosen =
                auto_method(!args->src_image.empty() && !args->tgt_image.empty());
            args->options.method = chosen.method;
            method_choice = chosen.reason;
        }
        bind_learned_method(args->options, args->learned);
        args->options.validate();
        // Images are checked even when the method ignores them, so a bad path fails now and
        // not in a later learned run.
        PairViews views;
        if (!args->src_image.empty()) {
            views.src_image = io::read_color_image(args->src_image);
            views.src_name = args->src_image;
        }
        if (!args->tgt_image.empty()) {
            views.tgt_image = io::read_color_image(args->tgt_image);
            views.tgt_name = args->tgt_image;
        }
        const auto camera = [](const std::string& intrinsics, const std::string& image,
                               const ColorImage& im, const char* side) {
            if (image.empty()) {
                throw InvalidArgument(std::string("--") + side + "-intrinsics " + intrinsics +
                                      ": needs --" + side + "-image (K is that image's camera)");
            }
            return ViewCamera{io::read_intrinsics(intrinsics, im.width, im.height)};
        };
        if (!args->src_intrinsics.empty()) {
            views.src_camera = camera(args->src_intrinsics, args->src_image, views.src_image, "src");
        }
        if (!args->tgt_intrinsics.empty()) {
            views.tgt_camera = camera(args->tgt_intrinsics, args->tgt_image, views.tgt_image, "tgt");
        }
        if ((!args->src_image.empty() || !args->tgt_image.empty()) &&
            !args->options.estimator.needs_images) {
            // Never a silent no-op: the user asked for images to matter.
            std::cerr << "gmf register: warning: --method " << args->options.method
                      << (method_choice.empty() ? "" : " (auto)")
                      << (args->options.estimator ? " (this model was trained without images)"
                                                  : "")
                      << " does not read images; --src-image/--tgt-image only checked\n";
        }
        if (args->options.estimator.needs_images && !views.has_images()) {
            throw InvalidArgument("--method " + args->options.method +
                                  ": this model was trained with GMF and fuses the two views; "
                                  "give --src-image and --tgt-image");
        }
        // Read before the registration runs: a bad --gt file should not cost one.
        std::optional<Eigen::Matrix4d> gt;
        if (!args->gt.empty()) gt = io::read_pose(args->gt);
        const auto t0 = std::chrono::steady_clock::now();
        const PointCloud src = read_registration_cloud(args->src);
        const PointCloud tgt = read_registration_cloud(args->tgt);
        pipeline::PairRegistration reg;
        if (!args->corr.empty()) {
            reg.correspondences = io::read_correspondences(args->corr);
            // Too few to define a rigid transform is bad input, not an algorithmic failure.
            if (reg.correspondences.size() < 3) {
                throw InvalidArgument(args->corr + ": " +
                                      std::to_string(reg.correspondences.size()) +
                                      " correspondences; a rigid transform needs at least 3");
            }
            reg.result = with_cloud_name(args->corr, [&] {
                return pipeline::estimate_transform(reg.correspondences, args->options, views);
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
        nlohmann::json j;
        nlohmann::json T = nlohmann::json::array();
        for (int row = 0; row < 4; ++row) {
            T.push_back({r.T_tgt_src(row, 0), r.T_tgt_src(row, 1), r.T_tgt_src(row, 2),
                         r.T_tgt_src(row, 3)});
        }
        j["transform"] = T;
        std::vector<std::size_t> inliers;
        for (std::size_t i = 0; i < r.inlier_mask.size(); ++i) {
            if (r.inlier_mask[i]) inliers.push_back(i);
        }
        j["inliers"] = inliers;
        j["num_correspondences"] = reg.correspondences.size();
        j["time_ms"] = ms;
        j["method"] = args->options.method;
        if (!method_choice.empty()) j["method_choice"] = method_choice;
        j["valid"] = r.valid;
        if (!r.valid) j["reason"] = r.reason;
        if (args->options.estimator) {
            // Whether the final selection ran, and which hypothesis it kept (learned, ransac).
            j["safeguard"] = args->learned.safeguard();
            if (!r.selected.empty()) j["selected"] = r.selected;
        }
        if (gt) {
            const double re = evaluation::rotation_error_deg(r.T_tgt_src.topLeftCorner<3, 3>(),
                                                             gt->topLeftCorner<3, 3>());
            const double te = evaluation::translation_error_m(r.T_tgt_src.topRightCorner<3, 1>(),
                                                              gt->topRightCorner<3, 1>());
            j["RE"] = re;
            j["TE"] = te * 100.0;
            j["success"] = r.valid && re < protocol.max_rotation_deg && te < protocol.max_translation_m;
        }
        const std::string text = j.dump(2);
        std::printf("%s\n", text.c_str());
        if (!args->json.empty()) io::write_file_atomic(args->json, text + "\n");
        if (!r.valid) {
            std::fprintf(stderr, "gmf register: no valid transform: %s\n", r.reason.c_str());
            throw Exit{1};
        }
    });
}

}  // namespace gmf::app
