// SPDX-License-Identifier: MIT
#include "gmf/data/synth/fusion.hpp"

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/raster.hpp"
#include "gmf/geometry/voxel.hpp"

namespace gmf::data::synth {

PointCloud fuse_frames(const std::vector<DepthImage>& depths,
                       const std::vector<ColorImage>& colours,
                       const std::vector<Eigen::Matrix4d>& T_ref_frame, const PinholeIntrinsics& k,
                       const FusionOptions& options) {
    if (depths.size() != colours.size() || depths.size() != T_ref_frame.size()) {
        throw InvalidArgument("fuse_frames: " + std::to_string(depths.size()) + " depths, " +
                              std::to_string(colours.size()) + " colour images, " +
                              std::to_string(T_ref_frame.size()) + " poses: counts must agree");
    }
    const double half = 0.5 * options.extent, zmax = options.extent + 0.5;
    PointCloud raw;
    for (std::size_t f = 0; f < depths.size(); ++f) {
        const DepthImage& d = depths[f];
        const ColorImage& c = colours[f];
        if (d.width != c.width || d.height != c.height || d.width != k.width ||
            d.height != k.height) {
            throw InvalidArgument("fuse_frames: frame " + std::to_string(f) +
                                  ": depth, colour and intrinsics sizes differ");
        }
        const Eigen::Matrix3d R = T_ref_frame[f].topLeftCorner<3, 3>();
        const Eigen::Vector3d t = T_ref_frame[f].topRightCorner<3, 1>();
        for (int y = 0; y < d.height; y += options.stride) {
            for (int x = 0; x < d.width; x += options.stride) {
                const float z = d.at(x, y);
                if (!(z > 0.0f)) continue;
                const Eigen::Vector3d p = R * back_project(k, x, y, z) + t;
                if (std::abs(p.x()) > half || std::abs(p.y()) > half || p.z() > zmax) continue;
                const std::uint8_t* rgb = c.at(x, y);
                raw.points.push_back(p);
                raw.colors.emplace_back(rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0);
            }
        }
    }
    if (raw.empty()) return raw;
    return geometry::voxel_down_sample(raw, options.voxel_size);
}

}  // namespace gmf::data::synth
