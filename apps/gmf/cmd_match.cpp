// SPDX-License-Identifier: MIT
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "registration_flags.hpp"

namespace gmf::app {

void add_match(CLI::App& app) {
    struct Args {
        std::string src, tgt, out;
        bool quiet = false;
        pipeline::RegisterOptions options;
    };
    auto args = std::make_shared<Args>();
    auto* cmd = app.add_subcommand(
        "match", "FPFH descriptors of two clouds -> putative correspondences (a text file of "
                 "'xs ys zs xt yt zt src_index tgt_index' lines)");
    cmd->add_option("SRC", args->src, "source cloud (.ply, .pcd, .bin)")->required();
    cmd->add_option("TGT", args->tgt, "target cloud (.ply, .pcd, .bin)")->required();
    cmd->add_option("--out", args->out, "output correspondence file")->required();
    cmd->add_flag("--quiet", args->quiet, "print nothing on success");
    add_descriptor_flags(cmd, args->options);
    cmd->callback([args] {
        const auto t0 = std::chrono::steady_clock::now();
        const PointCloud src_cloud = read_registration_cloud(args->src);
        const PointCloud tgt_cloud = read_registration_cloud(args->tgt);
        const auto& fpfh = args->options.fpfh;
        const auto src = with_cloud_name(
            args->src, [&] { return geometry::fpfh_keypoints(src_cloud, fpfh); });
        const auto tgt = with_cloud_name(
            args->tgt, [&] { return geometry::fpfh_keypoints(tgt_cloud, fpfh); });
        const auto c = pipeline::match_keypoints(src, tgt, args->options);
        io::write_correspondences(args->out, c);
        const double ms = std::chrono::duration<double, std::milli>(
                              std::chrono::steady_clock::now() - t0)
                              .count();
        if (args->quiet) return;
        std::printf("%zu correspondences (%zu source and %zu target keypoints) -> %s in %.0f ms\n",
                    c.size(), src.cloud.size(), tgt.cloud.size(), args->out.c_str(), ms);
    });
}

}  // namespace gmf::app
