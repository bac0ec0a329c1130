// SPDX-License-Identifier: MIT
// A z-buffer triangle rasteriser for a pinhole camera (Open3D's RaycastingScene misses every ray
// in Debian's build, docs/toolchain.md §4). Pixels are sampled at integer coordinates, the
// convention of the back-projection x = (u - cx) z / fx that every RGB-D consumer uses, so a
// rendered depth back-projects onto the mesh exactly.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/data/synth/mesh.hpp"

namespace gmf::data::synth {

struct RenderBuffers {
    int width = 0;
    int height = 0;
    std::vector<float> depth;  // camera z in metres per pixel, 0 where no surface is seen
    std::vector<int> surface;  // index into Mesh::surfaces, -1 where no surface is seen

    std::size_t index(int x, int y) const { return std::size_t(y) * width + x; }
};

// Renders `mesh` for a camera with pose T_world_cam (camera to world; camera axes as in OpenCV and
// 3DMatch: x right, y down, z forward). Triangles are clipped at z = `near` metres.
RenderBuffers rasterize(const Mesh& mesh, const PinholeIntrinsics& intrinsics,
                        const Eigen::Matrix4d& T_world_cam, double near = 0.05);

// The camera-frame point seen at pixel (x, y) with depth z (the inverse of the projection).
inline Eigen::Vector3d back_project(const PinholeIntrinsics& k, double x, double y, double z) {
    return {(x - k.cx) * z / k.fx, (y - k.cy) * z / k.fy, z};
}

}  // namespace gmf::data::synth
